#pragma once
// An installed header that includes a detail/ header: tests/layers/check_layers.cmake must reject it.
#include "dcoupling/io/detail/internal.hpp"
