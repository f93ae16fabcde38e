#pragma once
// Each formation law's part of the scenario file, summary.json and `check`: its `controller:` keys
// and what it reports. One overload set per law (control/formation_laws.hpp lists the laws).
#include <nlohmann/json.hpp>
#include <string>

#include "dcoupling/control/formation_laws.hpp"
#include "dcoupling/scenario/yaml_reader.hpp"

namespace dcoupling::scenario {

/// controller: {law, gain, ...}: the law named by controller.law (default: the first law,
/// distance-coupled) with its keys read and checked; formation is the node errors about the
/// group size point at. n, m: the formation's dimension and agent count.
FormationLawParameters parse_law_keys(const YamlValue& controller, const YamlValue& formation, int n, int m);

/// The law's fields of summary.json's "controller" (besides "law").
void write_law_summary(const FormationLawVariant& law, nlohmann::json& out);

}  // namespace dcoupling::scenario
