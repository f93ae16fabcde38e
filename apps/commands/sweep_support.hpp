#pragma once
// Shared between `sweep` and `reproduce`: one scenario's trial and prediction functions.
#include <string>

#include "console.hpp"  // terminal_progress
#include "dcoupling/plot/gnuplot.hpp"
#include "dcoupling/scenario/scenario.hpp"
#include "dcoupling/scenario/scenario_sweep.hpp"
#include "dcoupling/studies/sweep.hpp"

namespace dcoupling::cli {

// The trial set-up moved to the scenario library (the Python bindings use it too).
using scenario::make_scenario_sweep;
using scenario::ScenarioSweep;

std::vector<double> parse_range(const std::string& text, const std::string& option);
plot::Figure roa_figure(const std::string& name, const std::string& data_file, const std::string& title,
                        bool rotations);
/// The same with any x axis (a --vary key path); `degrees` puts ticks every 90.
plot::Figure roa_figure(const std::string& name, const std::string& data_file, const std::string& title,
                        const std::string& xlabel, bool degrees);
/// `--vary KEY=FROM:TO:STEP` -> the key path and its values (rounded to 15 significant
/// digits); throws std::invalid_argument.
SweepKeyAxis parse_vary(const std::string& text);

}  // namespace dcoupling::cli
