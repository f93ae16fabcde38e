#include "sweep_support.hpp"

namespace dcoupling::cli {

ScenarioSweep make_scenario_sweep(const io::Scenario& scenario, bool sweep_rotation) {
  const bool keep = !sweep_rotation;
  const HomingScenario homing = scenario.homing;
  const SimulationOptions options = scenario.simulation;
  return {"homing " + scenario.source,
          [homing, options, keep](const SweepPoint& p, std::uint64_t seed) {
            return homing_trial(homing, options, p, keep, seed);
          },
          [homing, keep](const SweepPoint& p) { return homing_predicted_stable(homing, p, keep); }};
}

}  // namespace dcoupling::cli
