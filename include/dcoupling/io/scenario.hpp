#pragma once
/// Scenario files (YAML): the documented contract is docs/scenarios.md.
#include <cstdint>
#include <optional>
#include <string>

#include "dcoupling/io/yaml_reader.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/homing_scenario.hpp"
#include "dcoupling/sim/simulation_options.hpp"

namespace dcoupling::io {

enum class Task { homing, formation };

struct Scenario {
  std::string source;  ///< file name, for messages
  Task task = Task::homing;
  std::uint64_t seed = 1;
  SimulationOptions simulation;
  HomingScenario homing;        ///< task: homing
  FormationScenario formation;  ///< task: formation
};

/// Reads and validates a scenario; every problem is an InputError with file, line, key.
Scenario load_scenario(const std::string& path);
Scenario parse_scenario(const YamlValue& root);

/// Pieces shared by the scenario readers of every task.
SimulationOptions parse_simulation(const YamlValue& value);
NoiseModel parse_noise(const YamlValue& value);
/// `agent_model`: {dynamics, damping, offset, max_speed, max_turn_rate} (docs/scenarios.md).
AgentModel parse_agent_model(const YamlValue& value, int dimension);
/// An agent's `heading` (degrees) -> radians; a located error unless the model is a unicycle.
std::optional<double> parse_heading(const std::optional<YamlValue>& value, const AgentModel& model);
/// `control`: {period, delay} (docs/scenarios.md); period a whole multiple of dt.
SampledControl parse_control(const YamlValue& value, double dt);
/// A scalar alpha (-> alpha I) or an n x n matrix.
Eigen::MatrixXd parse_gain(const YamlValue& value, int dimension);
/// 2-D: degrees; 3-D: {axis: [x, y, z], angle: degrees}.
Eigen::MatrixXd parse_rotation(const YamlValue& value, int dimension);
/// 'all', 'reference', {reference: k} or a list of pairs [i, j] over `anchor_count` anchors.
/// `member` names what the indices count in messages: "anchor" (homing) or "agent" (formation).
PairSet parse_pairs(const YamlValue& value, int anchor_count, const std::string& member = "anchor");
/// The keys of task: formation (root is the whole scenario mapping).
FormationScenario parse_formation(const YamlValue& root);

}  // namespace dcoupling::io
