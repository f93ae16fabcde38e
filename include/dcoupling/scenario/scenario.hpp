#pragma once
/// Scenario files (YAML): the documented contract is docs/scenarios.md.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "dcoupling/scenario/yaml_reader.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/homing_scenario.hpp"
#include "dcoupling/sim/simulation_options.hpp"

namespace dcoupling::scenario {

/// What a scenario file describes (its `task:`).
using ScenarioTask = std::variant<HomingScenario, FormationScenario>;

class Scenario {
 public:
  std::string source;  ///< file name, for messages
  std::uint64_t seed = 1;
  SimulationOptions simulation;
  /// The YAML it was read from (load_scenario, the Python loaders; empty when parsed from a
  /// tree): a sweep over scenario keys reads it again with the swept values written in.
  std::string text;

  /// task: homing or task: formation.
  const ScenarioTask& task() const { return task_; }
  /// Replaces the task (a scenario assembled in code); the prepared task goes with the old one.
  void set_task(ScenarioTask task) {
    task_ = std::move(task);
    prepared_ = {};
  }
  bool is_homing() const { return std::holds_alternative<HomingScenario>(task_); }
  bool is_formation() const { return std::holds_alternative<FormationScenario>(task_); }
  /// The task's data; std::bad_variant_access when the scenario is of the other task.
  const HomingScenario& homing() const { return std::get<HomingScenario>(task_); }
  const FormationScenario& formation() const { return std::get<FormationScenario>(task_); }

  /// The task as parse_scenario prepared it, once (that is its validation): what `run`,
  /// `check`, `sweep` and the Python `simulate` use; for a task set in code, prepared now.
  /// The task changes only through set_task, which drops it, so it never describes another task.
  std::shared_ptr<const PreparedHoming> prepared_homing() const;
  std::shared_ptr<const FormationProblem> formation_problem() const;

 private:
  friend Scenario parse_scenario(const YamlValue& root);
  ScenarioTask task_;
  std::variant<std::shared_ptr<const PreparedHoming>, std::shared_ptr<const FormationProblem>> prepared_;
};

/// Reads and validates a scenario; every problem is an io::InputError with file, line, key.
Scenario load_scenario(const std::string& path);
Scenario parse_scenario(const YamlValue& root);

/// One key a law or a body owns (`controller:` / `agent_model:`), as docs/scenarios.md's table
/// and the template of `dcoupling new` show it (type, default and meaning are Markdown cells).
struct KeyDoc {
  std::string path;  ///< e.g. "controller.gain"
  std::string type, default_value, meaning;
  bool set = false;   ///< set in the template (else written commented out)
  std::string value;  ///< the template's value
};
/// A law's name (controller.law) or a body's (agent_model.dynamics) and the keys it owns.
struct OwnedKeyDocs {
  std::string_view owner;
  std::vector<KeyDoc> keys;
};
/// Every formation law's keys, in the order of control/formation_laws.hpp's list (the first
/// is the default law); controller.law itself is not among them.
std::vector<OwnedKeyDocs> formation_law_key_docs();
/// Every body's agent_model keys, in the order of control/agent_model.hpp's list (the first is
/// the default body); agent_model.dynamics itself is not among them.
std::vector<OwnedKeyDocs> agent_body_key_docs();

/// A located io::InputError at the first time-varying target (formation_schedule, agents[k].waypoints),
/// saying `why` that verb does not take one; nothing when the scenario has none.
void refuse_time_varying_targets(const YamlValue& root, const std::string& why);

}  // namespace dcoupling::scenario
