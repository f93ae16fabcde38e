#pragma once
// The library's bodies by name (SingleIntegratorBody::name, ...), for tests that run each:
// the parameters given are those of the body named (the others ignore them).
#include <Eigen/Core>
#include <limits>
#include <string_view>

#include "dcoupling/control/agent_model.hpp"

namespace dcoupling::testing {

inline AgentModel body_named(std::string_view name, const Eigen::MatrixXd& damping, double offset,
                             double max_speed = std::numeric_limits<double>::infinity(),
                             double max_turn_rate = std::numeric_limits<double>::infinity()) {
  if (name == DoubleIntegratorBody::name) return DoubleIntegratorBody{damping, max_speed};
  if (name == UnicycleBody::name) return UnicycleBody{offset, max_speed, max_turn_rate};
  return SingleIntegratorBody{max_speed};
}

}  // namespace dcoupling::testing
