#pragma once
// Where a key of a scenario is written, for refusals located after the scenario was read
// (live's and plant's of a law or a block they do not run).
#include <initializer_list>
#include <optional>
#include <string_view>

#include "dcoupling/scenario/scenario.hpp"
#include "dcoupling/scenario/yaml_reader.hpp"

namespace dcoupling::cli {

/// The line and column of `path` (e.g. controller, law); of its deepest key present when the
/// rest is missing; the file alone when none is.
inline io::SourceLocation key_location(const scenario::Scenario& scenario,
                                       std::initializer_list<std::string_view> path) {
  std::optional<scenario::YamlValue> at = scenario::load_yaml_text(scenario.text, scenario.source);
  io::SourceLocation where{scenario.source, 0, 0};
  for (const std::string_view key : path) {
    at = at->is_map() ? at->find(key) : std::nullopt;
    if (!at) break;
    where = at->location();
  }
  return where;
}

}  // namespace dcoupling::cli
