#pragma once
/// A scenario's region-of-attraction trial and prediction functions, shared by
/// `dcoupling sweep`, `dcoupling reproduce` and the Python bindings.
#include <string>

#include "dcoupling/studies/sweep.hpp"
#include "dcoupling/io/scenario.hpp"

namespace dcoupling::io {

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
/// The trials run with scenario.simulation (its `cancel` flag included).
ScenarioSweep make_scenario_sweep(const Scenario& scenario, bool sweep_rotation, bool sweep_perturbation);

}  // namespace dcoupling::io
