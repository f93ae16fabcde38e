#pragma once
// The warnings `run` and `check` both print before anything else: a loop the prediction calls
// unstable or marginal, and the scenario's own warnings.
#include <optional>
#include <string>
#include <vector>

#include "dcoupling/analysis/formation_linearization.hpp"
#include "dcoupling/analysis/homing_prediction.hpp"
#include "dcoupling/control/agent_model.hpp"

namespace dcoupling::cli {

/// The homing loop matrix's name in messages.
std::string homing_loop_name(const AgentModel& model);
void warn_unstable(const HomingPrediction& prediction, const AgentModel& model);
void warn_formation_unstable(const std::optional<FormationPrediction>& prediction);
void print_warnings(const std::vector<std::string>& warnings);

}  // namespace dcoupling::cli
