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

/// Trial and prediction for the scenario's task. Homing: `sweep_rotation` replaces the
/// anchors' rotation and the perturbation axis jitters the starts. Formation: they replace
/// start.rotation and start.perturbation. For formations `predicted_stable` is the homing
/// bound C R^T Hurwitz (with C = -I for the gradient law, i.e. cos(theta) > 0 in 2-D).
ScenarioSweep make_scenario_sweep(const io::Scenario& scenario, bool sweep_rotation, bool sweep_perturbation);

std::vector<double> parse_range(const std::string& text, const std::string& option);
std::string roa_csv(const std::vector<SweepCell>& cells, bool rotations, bool perturbations);
plot::Figure roa_figure(const std::string& name, const std::string& data_file, const std::string& title, bool rotations);

}  // namespace dcoupling::cli
