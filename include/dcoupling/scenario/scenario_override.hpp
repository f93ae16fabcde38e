#pragma once
/// A number written into a scenario's YAML tree at a key path (`sweep --vary KEY=...`),
/// before the scenario is read again: the key's own reader then validates it, with its
/// own located messages, so a key added to the scenario format later works unchanged.
#include <string>
#include <vector>

#include "dcoupling/scenario/yaml_reader.hpp"

namespace dcoupling::scenario {

/// One step of a key path: a mapping key, or (index >= 0) a list item.
struct KeyStep {
  std::string key;
  int index = -1;
};

/// `noise.magnitude`, `agents[0].start[1]`, `controller.gain[1][0]`: names of letters,
/// digits, '_' and '-', joined by '.', each followed by any number of [INDEX]. Throws
/// std::invalid_argument naming the path.
std::vector<KeyStep> parse_key_path(const std::string& path);

/// How messages name a swept key: the command line's `--vary KEY`, Python's `vary['KEY']`.
enum class KeySpelling { command_line, python };
std::string spell_swept_key(const std::string& key, KeySpelling spelling);

/// Writes `value` (a whole number as an integer, else the shortest round-trip decimal) at `path` under
/// `root`, in place: the tree is changed, so pass a fresh load. A value already there must be a number (else
/// an io::InputError at it: only numeric keys can be swept); a missing mapping key (and missing or empty
/// mappings on the way) is created, and the scenario reader then accepts it or names the nearest known key; a
/// list index must exist. The new number keeps the line and column of the one it replaces (a created key
/// those of its mapping), so a complaint about it points into the file. Throws io::InputError (located) or
/// std::invalid_argument (a malformed path).
void set_scenario_number(const YamlValue& root, const std::string& path, double value,
                         KeySpelling spelling = KeySpelling::command_line);

}  // namespace dcoupling::scenario
