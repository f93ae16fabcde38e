#include "dcoupling/scenario/scenario_override.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <stdexcept>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/io/number_format.hpp"

namespace dcoupling::scenario {

std::vector<KeyStep> parse_key_path(const std::string& path) {
  auto bad = [&](const std::string& why) {
    return InvalidInput("key path",
                        "names joined by '.', each with optional [INDEX], e.g. noise.magnitude or "
                        "agents[0].start[1]",
                        "'" + path + "' (" + why + ")");
  };
  auto name_char = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-'; };
  std::vector<KeyStep> steps;
  std::size_t i = 0;
  for (;;) {
    const std::size_t begin = i;
    while (i < path.size() && name_char(path[i])) ++i;
    if (i == begin)
      throw bad(i < path.size() ? std::string("unexpected '") + path[i] + "'" : "a name is missing");
    steps.push_back({path.substr(begin, i - begin), -1});
    while (i < path.size() && path[i] == '[') {
      const std::size_t digits = ++i;
      while (i < path.size() && std::isdigit(static_cast<unsigned char>(path[i]))) ++i;
      if (i == digits || i >= path.size() || path[i] != ']' || i - digits > 9)
        throw bad("an [INDEX] that is not a whole number below 1e9");
      steps.push_back({"", std::stoi(path.substr(digits, i - digits))});
      ++i;
    }
    if (i == path.size()) break;
    if (path[i] != '.') throw bad(std::string("unexpected '") + path[i] + "'");
    ++i;
  }
  return steps;
}

namespace {

// yaml-cpp has no public way to set a node's mark: parse the text placed at the mark's line
// and column instead (messages use only those two).
YAML::Node node_at(const YAML::Mark& mark, const std::string& text) {
  const int line = std::max(mark.line, 0), column = std::max(mark.column, 0);
  return YAML::Load(std::string(static_cast<std::size_t>(line), '\n') +
                    std::string(static_cast<std::size_t>(column), ' ') + text);
}

// Whole numbers as integers (the shortest form of 1e6 is "1e+06", which an integer key such
// as simulation.max_steps would refuse); anything else as the shortest round trip.
std::string number_text(double value) {
  if (std::trunc(value) == value && std::abs(value) < 9007199254740992.0)  // 2^53: exact
    return value_text(static_cast<long long>(value));
  return io::format_number(value);
}

}  // namespace

std::string spell_swept_key(const std::string& key, KeySpelling spelling) {
  return spelling == KeySpelling::python ? "vary['" + key + "']" : "--vary " + key;
}

void set_scenario_number(const YamlValue& root, const std::string& path, double value, KeySpelling spelling) {
  const std::vector<KeyStep> steps = parse_key_path(path);
  const auto file = std::make_shared<const std::string>(root.location().file);
  const std::string what = " (for " + spell_swept_key(path, spelling) + ")";
  YAML::Node node = root.node();  // a handle into root's tree: writes change it
  std::string at;                 // the path walked so far
  for (std::size_t s = 0; s < steps.size(); ++s) {
    const KeyStep& step = steps[s];
    const bool last = s + 1 == steps.size();
    const YamlValue here(node, at, file);
    if (step.index >= 0) {
      if (!node.IsSequence()) here.fail("a list, to take item [" + value_text(step.index) + "] of it" + what);
      if (static_cast<std::size_t>(step.index) >= node.size())
        here.fail("a list with an item [" + value_text(step.index) + "]" + what);
      at += "[" + value_text(step.index) + "]";
      node.reset(node[static_cast<std::size_t>(step.index)]);
      continue;
    }
    if (node.IsNull()) node = node_at(node.Mark(), "{}");  // `noise:` left empty: now a mapping
    if (!node.IsMap()) here.fail("a mapping, to hold the key '" + step.key + "'" + what);
    at += (at.empty() ? "" : ".") + step.key;
    bool found = false;
    for (auto it = node.begin(); it != node.end(); ++it)
      if (it->first.IsScalar() && it->first.Scalar() == step.key) {
        node.reset(it->second);
        found = true;
        break;
      }
    if (found) continue;
    // Missing: created at its mapping's place; the scenario reader decides whether it is a key.
    const YAML::Node child = node_at(node.Mark(), last ? number_text(value) : "{}");
    node.force_insert(node_at(node.Mark(), step.key), child);
    if (last) return;
    node.reset(child);
  }
  const YamlValue target(node, at, file);
  if (!node.IsNull()) {
    bool number = node.IsScalar();
    try {
      if (number) (void)target.as_number();
    } catch (const io::InputError&) {
      number = false;
    }
    if (!number) target.fail("a number (only numeric keys can be swept)" + what);
  }
  node = node_at(node.Mark(), number_text(value));  // replaces the value in the tree
}

}  // namespace dcoupling::scenario
