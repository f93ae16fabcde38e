#pragma once
// A prediction that includes the simulator: tests/layers/check_layers.cmake must reject it.
#include "dcoupling/sim/simulation_options.hpp"
