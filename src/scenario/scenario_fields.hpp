#pragma once
// The scenario readers' field parsers (every task's keys), shared by scenario.cpp and
// formation_scenario.cpp. Private to src/io: not installed; the API is load_scenario /
// parse_scenario (dcoupling/scenario/scenario.hpp).
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <variant>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/scenario/scenario.hpp"

namespace dcoupling::scenario {

/// Pieces shared by the scenario readers of every task.
SimulationOptions parse_simulation(const YamlValue& value);
NoiseModel parse_noise(const YamlValue& value);
/// `agent_model`: {dynamics, damping, offset, max_speed, max_turn_rate} (docs/scenarios.md).
AgentModel parse_agent_model(const YamlValue& value, int dimension);
/// An agent's `heading` (degrees) -> radians; a located error unless the model is a unicycle.
std::optional<double> parse_heading(const std::optional<YamlValue>& value, const AgentModel& model);
/// `control`: {period, delay} (docs/scenarios.md); period a whole multiple of dt.
SampledControl parse_control(const YamlValue& value, double dt);
/// `safety`: {radius, gamma, boundary, margin, neighbours, deadlock: {time, speed, sidestep}}
/// (docs/scenarios.md), validated against the body and dt with located errors.
SafetySettings parse_safety(const YamlValue& value, int dimension, const AgentModel& model, double dt);
/// A scalar alpha (-> alpha I) or an n x n matrix.
Eigen::MatrixXd parse_gain(const YamlValue& value, int dimension);
/// 2-D: degrees; 3-D: {axis: [x, y, z], angle: degrees}.
Eigen::MatrixXd parse_rotation(const YamlValue& value, int dimension);
/// 'all', 'reference', {reference: k} or a list of pairs [i, j] over `anchor_count` anchors.
/// `member` names what the indices count in messages: "anchor" (homing) or "agent" (formation).
PairSet parse_pairs(const YamlValue& value, int anchor_count, const std::string& member = "anchor");
/// The `t` of item `index` of a schedule (agents[].waypoints, formation_schedule): a finite
/// number, 0 for the first item, strictly after `previous` for the others (located errors).
double parse_schedule_time(const YamlValue& item, std::size_t index, double previous);
/// The keys of task: formation (root is the whole scenario mapping), with the scenario's
/// control; validated by preparing it once, into `prepared`.
FormationScenario parse_formation(const YamlValue& root, const SampledControl& control, double dt,
                                  std::shared_ptr<const FormationProblem>& prepared);

/// A core InvalidInput pinned to `node`, the scenario key its field names: with one entry
/// and a list there, item r of the list; the message is the detail (the location names the key).
[[noreturn]] void fail_at(const YamlValue& node, const InvalidInput& error);

/// Levenshtein distance, for "did you mean" (yaml_reader.cpp).
std::size_t edit_distance(std::string_view a, std::string_view b);

/// The alternative of a list of named classes (the laws' parameters, the bodies) whose `name`
/// is `name`, default-constructed; the first when none is (callers pass a checked choice).
template <class Variant, std::size_t I = 0>
Variant alternative_named(std::string_view name) {
  using A = std::variant_alternative_t<I, Variant>;
  if constexpr (I + 1 < std::variant_size_v<Variant>)
    if (A::name != name) return alternative_named<Variant, I + 1>(name);
  return A{};
}

}  // namespace dcoupling::scenario
