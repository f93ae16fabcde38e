#pragma once
// Shared between `sweep` and `reproduce`: one scenario's trial and prediction functions.
#include <string>

#include "dcoupling/analysis/sweep.hpp"
#include "dcoupling/io/scenario.hpp"
#include "dcoupling/plot/gnuplot.hpp"
#include "console.hpp"  // terminal_progress

namespace dcoupling::cli {

struct ScenarioSweep {
  std::string label;
  TrialFunction trial;
  PredictionFunction predicted;
};

/// Trial and prediction for the scenario's task. Homing: the swept rotation is applied on
/// top of the scenario's anchor_error (T becomes R T) and the perturbation axis jitters the
/// starts. Formation: the swept rotation is applied on top of start.rotation and the
/// perturbation replaces start.perturbation. The prediction is the shared verdict on the
/// law that is run: C (R T)^T for homing, the formation law's own linearisation at R X_eq.
ScenarioSweep make_scenario_sweep(const io::Scenario& scenario, bool sweep_rotation, bool sweep_perturbation);

std::vector<double> parse_range(const std::string& text, const std::string& option);
std::string roa_csv(const std::vector<SweepCell>& cells, bool rotations, bool perturbations);
plot::Figure roa_figure(const std::string& name, const std::string& data_file, const std::string& title, bool rotations);

}  // namespace dcoupling::cli
