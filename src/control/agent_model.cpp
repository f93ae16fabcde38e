#include "dcoupling/control/agent_model.hpp"

#include <stdexcept>

#include "dcoupling/core/invalid_input.hpp"

namespace dcoupling {

namespace agent_model_detail {

// GCC and clang emit each version and an ifunc resolver (x86-64 only; elsewhere one version).
// avx512f brings FMA: this file is compiled with -ffp-contract=off (src/CMakeLists.txt) so every
// clone gives the same bits; clang (whose inline headers already contract a * b + c) gets avx2
// and the baseline.
#if defined(__x86_64__) && !defined(__APPLE__) && !defined(__clang__)
#define DCOUPLING_AVX2_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#elif defined(__x86_64__) && !defined(__APPLE__)
#define DCOUPLING_AVX2_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define DCOUPLING_AVX2_CLONES
#endif

DCOUPLING_AVX2_CLONES
bool unicycle_points_kernel(double offset, const double* states, double* points, double* headings,
                            Eigen::Index m) noexcept {
  std::uint64_t range_flags = 0;
  for (Eigen::Index k = 0; k < m; ++k) {
    const double theta = states[3 * k + 2];
    range_flags |= sin_cos_range_flag(theta);
    double s, c;
    sin_cos_reduced(theta, s, c);
    headings[2 * k] = c;
    headings[2 * k + 1] = s;
    points[2 * k] = states[3 * k] + offset * c;
    points[2 * k + 1] = states[3 * k + 1] + offset * s;
  }
  return sin_cos_in_range(range_flags);
}

DCOUPLING_AVX2_CLONES
void unicycle_derivatives_kernel(const AgentModel& model, const double* headings, const double* commands,
                                 double* derivatives, Eigen::Index m) noexcept {
  const double inverse_offset = 1.0 / model.offset, max_speed = model.max_speed,
               max_turn_rate = model.max_turn_rate;
  for (Eigen::Index k = 0; k < m; ++k)
    AgentModel::unicycle_rates(headings[2 * k], headings[2 * k + 1], commands[2 * k], commands[2 * k + 1],
                               inverse_offset, max_speed, max_turn_rate, derivatives[3 * k],
                               derivatives[3 * k + 1], derivatives[3 * k + 2]);
}

#undef DCOUPLING_AVX2_CLONES

}  // namespace agent_model_detail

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
  Eigen::VectorXd x(state_size(static_cast<int>(point.size())));
  initial_state(point, heading, x);
  return x;
}

}  // namespace dcoupling
