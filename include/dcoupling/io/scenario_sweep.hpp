#pragma once
/// A scenario's region-of-attraction trial and prediction functions, shared by
/// `dcoupling sweep`, `dcoupling reproduce` and the Python bindings.
#include <string>

#include "dcoupling/analysis/sweep.hpp"
#include "dcoupling/io/scenario.hpp"

namespace dcoupling::io {

struct ScenarioSweep {
  std::string label;
  TrialFunction trial;
  PredictionFunction predicted;
};

/// Trial and prediction for the scenario's task. Homing: `sweep_rotation` replaces the
/// anchors' rotation and the perturbation axis jitters the starts. Formation: they replace
/// start.rotation and start.perturbation. For formations `predicted_stable` is the homing
/// bound C R^T Hurwitz (with C = -I for the gradient law, i.e. cos(theta) > 0 in 2-D).
/// The trials run with scenario.simulation (its `cancel` flag included).
ScenarioSweep make_scenario_sweep(const Scenario& scenario, bool sweep_rotation, bool sweep_perturbation);

}  // namespace dcoupling::io
