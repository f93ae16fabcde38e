#pragma once
// Each body's part of the scenario file, summary.json and `check` (src/scenario/agent_body_keys.cpp,
// one overload set per body; control/agent_model.hpp lists the bodies). The entry points are
// parse_agent_model / parse_heading (scenario_fields.hpp), agent_model_json and
// write_agent_model_check (dcoupling/scenario/detail/summary_json.hpp), and:
#include "dcoupling/control/agent_model.hpp"

namespace dcoupling::scenario {

/// Whether the body's agents may give a `heading` (its state has one: the unicycle).
bool body_has_heading(const AgentModel& model);

}  // namespace dcoupling::scenario
