#include "dcoupling/control/agent_model.hpp"

#include <stdexcept>

#include "dcoupling/core/invalid_input.hpp"

namespace dcoupling {

std::string_view to_string(AgentDynamics dynamics) {
  switch (dynamics) {
    case AgentDynamics::single_integrator: return "single-integrator";
    case AgentDynamics::double_integrator: return "double-integrator";
    case AgentDynamics::unicycle: return "unicycle";
  }
  return "single-integrator";
}

int AgentModel::state_size(int n) const {
  switch (dynamics) {
    case AgentDynamics::single_integrator: return n;
    case AgentDynamics::double_integrator: return 2 * n;
    case AgentDynamics::unicycle: return 3;
  }
  return n;
}

void AgentModel::validate(int n) const {
  if (!(max_speed > 0.0))
    throw InvalidInput("agent_model.max_speed", "a speed > 0", std::to_string(max_speed));
  if (!(max_turn_rate > 0.0))
    throw InvalidInput("agent_model.max_turn_rate", "a rate > 0", std::to_string(max_turn_rate));
  if (dynamics != AgentDynamics::unicycle && std::isfinite(max_turn_rate))
    throw InvalidInput("agent_model.max_turn_rate", "only with dynamics: unicycle");
  if (dynamics == AgentDynamics::double_integrator) {
    if (damping.rows() != n || damping.cols() != n)
      throw InvalidInput("agent_model.damping",
                         "a scalar or a " + std::to_string(n) + "x" + std::to_string(n) + " matrix",
                         std::to_string(damping.rows()) + "x" + std::to_string(damping.cols()));
    if (!damping.allFinite()) throw InvalidInput("agent_model.damping", "finite numbers");
  }
  if (dynamics == AgentDynamics::unicycle) {
    if (n != 2)
      throw InvalidInput("agent_model.dynamics", "a 2-D scenario for unicycle", std::to_string(n) + "-D");
    if (!(offset > 0.0) || !std::isfinite(offset))
      throw InvalidInput("agent_model.offset",
                         "a finite offset > 0 (the ranging point ahead of the axle; 0 makes the point "
                         "uncontrollable sideways)",
                         std::to_string(offset));
  }
}

std::vector<std::string> AgentModel::state_column_names(int n) const {
  if (dynamics == AgentDynamics::unicycle) return {"heading"};
  if (dynamics != AgentDynamics::double_integrator) return {};
  static const char* names[] = {"vx", "vy", "vz"};
  std::vector<std::string> out;
  for (int i = 0; i < n; ++i) out.push_back(n <= 3 ? std::string(names[i]) : "vx" + std::to_string(i + 1));
  return out;
}

int AgentModel::state_column_count(int n) const { return static_cast<int>(state_column_names(n).size()); }

Eigen::MatrixXd AgentModel::closed_loop_matrix(const Eigen::MatrixXd& J, int n) const {
  if (dynamics != AgentDynamics::double_integrator) return J;
  const Eigen::Index size = J.rows();
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(2 * size, 2 * size);
  out.topRightCorner(size, size).setIdentity();
  out.bottomLeftCorner(size, size) = J;
  for (Eigen::Index k = 0; k < size / n; ++k) out.block(size + k * n, size + k * n, n, n) = -damping;
  return out;
}

std::string AgentModel::prediction_note() const {
  std::string note;
  if (dynamics == AgentDynamics::double_integrator)
    note = "double integrator: eigenvalues of [[0, I], [J, -D]], J the single-integrator loop";
  if (dynamics == AgentDynamics::unicycle)
    note =
        "unicycle: the prediction of its ranging point, which follows the single-integrator loop p' = u "
        "exactly "
        "while unsaturated";
  if (saturates())
    note += std::string(note.empty() ? "" : "; ") +
            "saturation (max_speed/max_turn_rate): the prediction is local, for commands within the limits";
  return note;
}

Eigen::VectorXd AgentModel::initial_state(const Eigen::VectorXd& point, double heading) const {
  const Eigen::Index n = point.size();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(state_size(static_cast<int>(n)));
  if (dynamics == AgentDynamics::unicycle) {
    x[0] = point[0] - offset * std::cos(heading);
    x[1] = point[1] - offset * std::sin(heading);
    x[2] = heading;
    return x;
  }
  x.head(n) = point;
  return x;
}

}  // namespace dcoupling
