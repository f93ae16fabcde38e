#pragma once
/// A body with inertia: state (x, v) (2n), x' = v, v' = u - D v, |v| <= max_speed between steps
/// (u is the commanded acceleration; the agent knows v by odometry). The ranging point is x.
#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "dcoupling/control/agent_body.hpp"
#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"

namespace dcoupling {

struct DoubleIntegratorBody {
  static constexpr std::string_view name = "double-integrator";
  Eigen::MatrixXd damping;                                     ///< D, n x n
  double max_speed = std::numeric_limits<double>::infinity();  ///< |v|

  bool saturates() const { return std::isfinite(max_speed); }
  bool moves_as_commanded() const { return false; }
  /// The state holds a velocity: converged then also means stopped.
  bool has_speed_state() const { return true; }
  /// constrain() can change a state only with a speed limit.
  bool constrains() const { return std::isfinite(max_speed); }
  int state_size(int n) const { return 2 * n; }
  void validate(int n) const {
    if (!(max_speed > 0.0)) throw InvalidInput("agent_model.max_speed", "a speed > 0", value_text(max_speed));
    if (damping.rows() != n || damping.cols() != n)
      throw InvalidInput("agent_model.damping",
                         "a scalar or a " + value_text(n) + "x" + value_text(n) + " matrix",
                         value_text(damping.rows()) + "x" + value_text(damping.cols()));
    if (!damping.allFinite()) throw InvalidInput("agent_model.damping", "finite numbers");
  }
  /// [[0, I], [J, -(I_m ⊗ D)]] over (positions, velocities).
  Eigen::MatrixXd closed_loop_matrix(const Eigen::MatrixXd& J, int n) const {
    const Eigen::Index size = J.rows();
    Eigen::MatrixXd out = Eigen::MatrixXd::Zero(2 * size, 2 * size);
    out.topRightCorner(size, size).setIdentity();
    out.bottomLeftCorner(size, size) = J;
    for (Eigen::Index k = 0; k < size / n; ++k) out.block(size + k * n, size + k * n, n, n) = -damping;
    return out;
  }
  /// How messages write closed_loop_matrix with J written `J`.
  std::string closed_loop_text(std::string_view J) const { return "[[0, I], [" + std::string(J) + ", -D]]"; }
  /// ‖.‖_F² adds the identity block (n m) and m ‖D‖_F².
  double closed_loop_norm(double J, Eigen::Index entries, Eigen::Index agents) const {
    return std::sqrt(J * J + static_cast<double>(entries) +
                     static_cast<double>(agents) * damping.squaredNorm());
  }
  std::string prediction_note() const {
    return saturation_note(
        saturates(), "double integrator: eigenvalues of [[0, I], [J, -D]], J the single-integrator loop");
  }
  double ranging_speed_bound() const { return max_speed; }
  /// vx, vy[, vz] (vx1, vx2, ... beyond 3-D).
  std::vector<std::string> state_column_names(int n) const {
    static const char* names[] = {"vx", "vy", "vz"};
    std::vector<std::string> out;
    for (int i = 0; i < n; ++i) out.push_back(n <= 3 ? std::string(names[i]) : "vx" + value_text(i + 1));
    return out;
  }

  template <class Point, class State>
  void initial_state(const Eigen::MatrixBase<Point>& point, double,
                     const Eigen::MatrixBase<State>& state_out) const noexcept {
    auto& x = const_cast<Eigen::MatrixBase<State>&>(state_out);
    x.setZero();
    x.head(point.size()) = point;
  }
  template <class State, class Point>
  void ranging_point(const Eigen::MatrixBase<State>& state,
                     const Eigen::MatrixBase<Point>& point_out) const noexcept {
    auto& p = const_cast<Eigen::MatrixBase<Point>&>(point_out);
    p = state.head(p.size());
  }
  template <class State, class Command, class Derivative>
  void derivative(const Eigen::MatrixBase<State>& state, const Eigen::MatrixBase<Command>& command,
                  const Eigen::MatrixBase<Derivative>& derivative_out) const noexcept {
    auto& dx = const_cast<Eigen::MatrixBase<Derivative>&>(derivative_out);
    const Eigen::Index n = command.size();
    if (n == 2) return step<2>(Eigen::Matrix2d(damping), state, command, dx);
    if (n == 3) return step<3>(Eigen::Matrix3d(damping), state, command, dx);
    dx.head(n) = state.tail(n);
    dx.tail(n) = command;
    dx.tail(n).noalias() -= damping * state.tail(n);
  }
  /// The top half of each column, copied with fixed sizes in 2-D and 3-D (a dynamic-size
  /// strided block copy was a seventh of its formation step).
  template <class States, class Points, class Cache>
  void ranging_points(const Eigen::MatrixBase<States>& states, const Eigen::MatrixBase<Points>& points_out,
                      const Eigen::MatrixBase<Cache>&) const noexcept {
    auto& p = const_cast<Eigen::MatrixBase<Points>&>(points_out);
    if (p.rows() == 2) return copy_top_rows<2>(states, p);
    if (p.rows() == 3) return copy_top_rows<3>(states, p);
    p = states.topRows(p.rows());
  }
  template <class States, class Commands, class Derivatives, class Cache>
  void derivatives(const Eigen::MatrixBase<States>& states, const Eigen::MatrixBase<Commands>& commands,
                   const Eigen::MatrixBase<Derivatives>& derivatives_out,
                   const Eigen::MatrixBase<Cache>&) const noexcept {
    derivatives(states, commands, derivatives_out);
  }
  /// Agent by agent with a fixed-size D in 2-D and 3-D (the same products and sums as the
  /// dynamic form, without a general matrix product's packing).
  template <class States, class Commands, class Derivatives>
  void derivatives(const Eigen::MatrixBase<States>& states, const Eigen::MatrixBase<Commands>& commands,
                   const Eigen::MatrixBase<Derivatives>& derivatives_out) const noexcept {
    auto& dx = const_cast<Eigen::MatrixBase<Derivatives>&>(derivatives_out);
    const Eigen::Index n = commands.rows();
    if (n == 2) return group_step<2>(states, commands, dx);
    if (n == 3) return group_step<3>(states, commands, dx);
    dx.topRows(n) = states.bottomRows(n);
    dx.bottomRows(n) = commands;
    dx.bottomRows(n).noalias() -= damping * states.bottomRows(n);
  }
  /// The velocity clipped to max_speed after every step (a velocity limit acting between
  /// steps, as a motor controller's would).
  template <class State>
  void constrain(const Eigen::MatrixBase<State>& state_io) const noexcept {
    if (!std::isfinite(max_speed)) return;
    auto& x = const_cast<Eigen::MatrixBase<State>&>(state_io);
    const Eigen::Index n = x.size() / 2;
    const double speed = x.tail(n).norm();
    if (speed > max_speed) x.tail(n) *= max_speed / speed;
  }
  template <class State, class Columns>
  void state_columns(const Eigen::MatrixBase<State>& state,
                     const Eigen::MatrixBase<Columns>& columns_out) const noexcept {
    auto& out = const_cast<Eigen::MatrixBase<Columns>&>(columns_out);
    out = state.tail(out.size());
  }
  /// |v|: convergence also asks the agent to stop.
  template <class State>
  double speed(const Eigen::MatrixBase<State>& state) const noexcept {
    return state.tail(state.size() / 2).norm();
  }

 private:
  template <int N, class States, class Points>
  static void copy_top_rows(const Eigen::MatrixBase<States>& states, Points& p) noexcept {
    for (Eigen::Index k = 0; k < states.cols(); ++k)
      p.col(k).template head<N>() = states.col(k).template head<N>();
  }
  template <int N, class States, class Commands, class Derivatives>
  void group_step(const Eigen::MatrixBase<States>& states, const Eigen::MatrixBase<Commands>& commands,
                  Derivatives& dx) const noexcept {
    const Eigen::Matrix<double, N, N> D = damping;
    for (Eigen::Index k = 0; k < states.cols(); ++k) step<N>(D, states.col(k), commands.col(k), dx.col(k));
  }
  // One agent: (x, v)' = (v, u - D v), the same arithmetic for the per-agent and group forms.
  template <int N, class State, class Command, class Derivative>
  static void step(const Eigen::Matrix<double, N, N>& D, const State& state, const Command& command,
                   Derivative&& dx) noexcept {
    // Fixed-size copies: a dynamic-size operand would make Eigen evaluate D v into a heap temporary.
    const Eigen::Matrix<double, N, 1> v = state.template tail<N>(), u = command;
    dx.template head<N>() = v;
    dx.template tail<N>() = u - D * v;
  }
};
static_assert(AgentBodyClass<DoubleIntegratorBody>);

}  // namespace dcoupling
