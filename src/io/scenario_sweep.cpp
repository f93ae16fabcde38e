#include "dcoupling/io/scenario_sweep.hpp"

#include <memory>

namespace dcoupling::io {

ScenarioSweep make_scenario_sweep(const Scenario& scenario, bool sweep_rotation, bool sweep_perturbation) {
  if (scenario.task == Task::formation) {
    const auto problem = std::make_shared<const FormationProblem>(prepare_formation(scenario.formation));
    const FormationScenario formation = scenario.formation;
    const SimulationOptions options = scenario.simulation;
    return {std::string("formation (") + std::string(to_string(formation.law)) + ") " + scenario.source,
            [problem, formation, options, sweep_rotation, sweep_perturbation](const SweepPoint& p, std::uint64_t seed) {
              return formation_trial(*problem, formation, options, p, sweep_rotation, sweep_perturbation, seed);
            },
            [problem, formation, sweep_rotation](const SweepPoint& p) {
              return formation_sweep_prediction(*problem, formation, p, sweep_rotation);
            }};
  }
  const bool keep = !sweep_rotation;
  const HomingScenario homing = scenario.homing;
  const SimulationOptions options = scenario.simulation;
  return {"homing " + scenario.source,
          [homing, options, keep](const SweepPoint& p, std::uint64_t seed) {
            return homing_trial(homing, options, p, keep, seed);
          },
          [homing, keep](const SweepPoint& p) { return homing_sweep_prediction(homing, p, keep); }};
}

}  // namespace dcoupling::io
