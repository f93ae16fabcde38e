#pragma once
/// Scenario files (YAML): the documented contract is docs/scenarios.md.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <variant>

#include "dcoupling/io/yaml_reader.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/homing_scenario.hpp"
#include "dcoupling/sim/simulation_options.hpp"

namespace dcoupling::io {

/// What a scenario file describes (its `task:`).
using ScenarioTask = std::variant<HomingScenario, FormationScenario>;

struct Scenario {
  std::string source;  ///< file name, for messages
  std::uint64_t seed = 1;
  SimulationOptions simulation;
  ScenarioTask task;  ///< task: homing or task: formation

  bool is_homing() const { return std::holds_alternative<HomingScenario>(task); }
  bool is_formation() const { return std::holds_alternative<FormationScenario>(task); }
  /// The task's data; std::bad_variant_access when the scenario is of the other task.
  const HomingScenario& homing() const { return std::get<HomingScenario>(task); }
  HomingScenario& homing() { return std::get<HomingScenario>(task); }
  const FormationScenario& formation() const { return std::get<FormationScenario>(task); }
  FormationScenario& formation() { return std::get<FormationScenario>(task); }

  /// The task as parse_scenario prepared it, once (that is its validation): what `run`,
  /// `check`, `sweep` and the Python `simulate` use. A caller that edits `task` afterwards
  /// resets it (or prepares its edited copy itself: prepare_homing / prepare_formation).
  std::variant<std::shared_ptr<const PreparedHoming>, std::shared_ptr<const FormationProblem>> prepared;
  /// `prepared`, or (a scenario assembled in code, never parsed) the task prepared now.
  std::shared_ptr<const PreparedHoming> prepared_homing() const;
  std::shared_ptr<const FormationProblem> formation_problem() const;
  /// The YAML it was read from (load_scenario, the Python loaders; empty when parsed from a
  /// tree): a sweep over scenario keys reads it again with the swept values written in.
  std::string text;
};

/// Reads and validates a scenario; every problem is an InputError with file, line, key.
Scenario load_scenario(const std::string& path);
Scenario parse_scenario(const YamlValue& root);

/// A located InputError at the first time-varying target (formation_schedule, agents[k].waypoints),
/// saying `why` that verb does not take one; nothing when the scenario has none.
void refuse_time_varying_targets(const YamlValue& root, const std::string& why);

}  // namespace dcoupling::io
