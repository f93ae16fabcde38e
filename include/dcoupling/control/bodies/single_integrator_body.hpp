#pragma once
/// The paper's body: state x (n), x' = sat(u, max_speed). The state is the ranging point.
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

struct SingleIntegratorBody {
  static constexpr std::string_view name = "single-integrator";
  double max_speed = std::numeric_limits<double>::infinity();  ///< |u|

  bool saturates() const { return std::isfinite(max_speed); }
  /// The paper's unsaturated single integrator moves as commanded: the loop short-cuts it.
  bool moves_as_commanded() const { return !saturates(); }
  bool has_speed_state() const { return false; }
  bool constrains() const { return false; }
  int state_size(int n) const { return n; }
  void validate(int) const {
    if (!(max_speed > 0.0)) throw InvalidInput("agent_model.max_speed", "a speed > 0", value_text(max_speed));
  }
  /// J itself: x' = u (eq:formation_control's loop).
  Eigen::MatrixXd closed_loop_matrix(const Eigen::MatrixXd& J, int) const { return J; }
  std::string closed_loop_text(std::string_view J) const { return std::string(J); }
  /// ‖closed_loop_matrix‖_F from ‖J‖_F, J over `entries` = n m coordinates of `agents` agents.
  double closed_loop_norm(double J, Eigen::Index, Eigen::Index) const { return J; }
  std::string prediction_note() const { return saturation_note(saturates(), {}); }
  /// A bound on |p'| (the barrier filter's margins).
  double ranging_speed_bound() const { return max_speed; }
  std::vector<std::string> state_column_names(int) const { return {}; }

  template <class Point, class State>
  void initial_state(const Eigen::MatrixBase<Point>& point, double,
                     const Eigen::MatrixBase<State>& state_out) const noexcept {
    const_cast<Eigen::MatrixBase<State>&>(state_out) = point;
  }
  template <class State, class Point>
  void ranging_point(const Eigen::MatrixBase<State>& state,
                     const Eigen::MatrixBase<Point>& point_out) const noexcept {
    const_cast<Eigen::MatrixBase<Point>&>(point_out) = state;
  }
  template <class State, class Command, class Derivative>
  void derivative(const Eigen::MatrixBase<State>&, const Eigen::MatrixBase<Command>& command,
                  const Eigen::MatrixBase<Derivative>& derivative_out) const noexcept {
    auto& dx = const_cast<Eigen::MatrixBase<Derivative>&>(derivative_out);
    dx = command;
    if (std::isfinite(max_speed)) {
      const double speed = dx.norm();
      if (speed > max_speed) dx *= max_speed / speed;
    }
  }
  template <class States, class Points, class Cache>
  void ranging_points(const Eigen::MatrixBase<States>& states, const Eigen::MatrixBase<Points>& points_out,
                      const Eigen::MatrixBase<Cache>&) const noexcept {
    const_cast<Eigen::MatrixBase<Points>&>(points_out) = states;
  }
  template <class States, class Commands, class Derivatives, class Cache>
  void derivatives(const Eigen::MatrixBase<States>& states, const Eigen::MatrixBase<Commands>& commands,
                   const Eigen::MatrixBase<Derivatives>& derivatives_out,
                   const Eigen::MatrixBase<Cache>&) const noexcept {
    derivatives(states, commands, derivatives_out);
  }
  template <class States, class Commands, class Derivatives>
  void derivatives(const Eigen::MatrixBase<States>& states, const Eigen::MatrixBase<Commands>& commands,
                   const Eigen::MatrixBase<Derivatives>& derivatives_out) const noexcept {
    auto& dx = const_cast<Eigen::MatrixBase<Derivatives>&>(derivatives_out);
    for (Eigen::Index k = 0; k < states.cols(); ++k) derivative(states.col(k), commands.col(k), dx.col(k));
  }
  template <class State>
  void constrain(const Eigen::MatrixBase<State>&) const noexcept {}
  template <class State, class Columns>
  void state_columns(const Eigen::MatrixBase<State>&, const Eigen::MatrixBase<Columns>&) const noexcept {}
  template <class State>
  double speed(const Eigen::MatrixBase<State>&) const noexcept {
    return 0.0;
  }
};
static_assert(AgentBodyClass<SingleIntegratorBody>);

}  // namespace dcoupling
