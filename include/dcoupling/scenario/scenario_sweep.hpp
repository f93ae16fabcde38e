#pragma once
/// A scenario's region-of-attraction trial and prediction functions, shared by
/// `dcoupling sweep`, `dcoupling reproduce` and the Python bindings.
#include <atomic>
#include <string>

#include "dcoupling/scenario/scenario.hpp"
#include "dcoupling/scenario/scenario_override.hpp"
#include "dcoupling/studies/sweep.hpp"

namespace dcoupling::scenario {

struct ScenarioSweep {
  std::string label;
  TrialFunction trial;
  PredictionFunction predicted;
};

/// Trial and prediction for the scenario's task. A time-varying target (agents[].waypoints,
/// formation_schedule) is refused with an io::InputError at its key (located when the scenario
/// has its text). Homing: the swept rotation is applied on
/// top of the scenario's anchor_error (T becomes R T) and the perturbation axis jitters the
/// starts. Formation: the swept rotation is applied on top of start.rotation and the
/// perturbation replaces start.perturbation. The prediction is the shared verdict on the
/// law that is run: C (R T)^T for homing, the formation law's own linearisation at R X_eq.
/// The trials run with scenario.simulation (its `cancel` flag included).
ScenarioSweep make_scenario_sweep(const Scenario& scenario, bool sweep_rotation, bool sweep_perturbation);

/// The same over `spec`'s axes, scenario keys included (`sweep --vary`): for every
/// combination of the keys' values, the scenario text is loaded again, the values written
/// in (set_scenario_number) and the whole scenario read and validated again; that
/// scenario's trial and prediction then serve the cells with those values. So a key added
/// to the scenario format later is sweepable unchanged, with its own checks. Every
/// combination is read here, before any trial: a value the scenario refuses is an
/// io::InputError at the key's place in the file, naming the swept values. `name` is the
/// file's name for messages; `cancel` (may be null) goes into every trial's options;
/// `spelling` how the messages name a swept key (`--vary KEY` or Python's `vary['KEY']`).
ScenarioSweep make_scenario_sweep(const std::string& scenario_text, const std::string& name,
                                  const SweepSpec& spec, const std::atomic<bool>* cancel = nullptr,
                                  KeySpelling spelling = KeySpelling::command_line);

/// A swept key's axis: `key` checked as a key path, its values from..to by step (`to`
/// included to rounding), each rounded to 15 significant digits (3 x 0.05 is swept and
/// written as 0.15, the number a user would write). Throws std::invalid_argument naming
/// the key. `sweep --vary KEY=FROM:TO:STEP` and Python's `sweep(vary=...)`.
SweepKeyAxis key_axis(const std::string& key, double from, double to, double step);

}  // namespace dcoupling::scenario
