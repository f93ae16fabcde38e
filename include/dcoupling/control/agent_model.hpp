#pragma once
/// What an agent's body does with the command u: the library's bodies, listed once. A body is
/// one unit:
///  - its class in control/bodies/ (an AgentBodyClass, control/agent_body.hpp): state size,
///    initial state, ranging point, derivative, limits, extra output columns and its prediction,
///  - its line in AgentBodyVariant below,
///  - its scenario keys, summary fields and `check` line in src/scenario/agent_body_keys.cpp, and
///    its step in `dcoupling export`'s header (src/codegen/body_steps.cpp).
/// Every place that depends on the body visits the variant, so adding an alternative makes the
/// compiler list each place that must handle it (docs/architecture.md, "Adding a body").
///
/// For every body, positions (start, target, equilibrium, final, trajectory x,y[,z]) are those
/// of the ranging point: the estimator and the controller see only p.
#include <Eigen/Core>
#include <cmath>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "dcoupling/control/agent_body.hpp"
#include "dcoupling/control/bodies/double_integrator_body.hpp"
#include "dcoupling/control/bodies/single_integrator_body.hpp"
#include "dcoupling/control/bodies/unicycle_body.hpp"

namespace dcoupling {

/// The bodies a scenario's agent_model.dynamics can name; the first is the default.
using AgentBodyVariant = std::variant<SingleIntegratorBody, DoubleIntegratorBody, UnicycleBody>;

template <class... B>
constexpr bool bodies_line_up(std::variant<B...>*) {
  return (AgentBodyClass<B> && ...);
}
static_assert(bodies_line_up(static_cast<AgentBodyVariant*>(nullptr)),
              "each AgentBodyVariant alternative is an AgentBodyClass (control/agent_body.hpp)");

/// Every body's name, in variant order (the choices agent_model.dynamics accepts).
std::vector<std::string_view> body_names();

/// The library's bodies as one AgentBody: each member visits the variant once, so a group
/// step visits once per call, not per agent.
struct AgentModel {
  AgentBodyVariant body;

  AgentModel() = default;
  template <class B>
  requires std::is_constructible_v<AgentBodyVariant, B&&> &&
      (!std::is_same_v<std::decay_t<B>, AgentModel>)AgentModel(B&& b)
      : body(std::forward<B>(b)) {}  // NOLINT: a body is an AgentModel

  /// The scenario's and summary's word: "single-integrator", "double-integrator", "unicycle".
  std::string_view name() const {
    return std::visit([](const auto& b) { return std::string_view(std::decay_t<decltype(b)>::name); }, body);
  }
  template <class B>
  const B* as() const {
    return std::get_if<B>(&body);
  }
  double max_speed() const {
    return std::visit([](const auto& b) { return b.max_speed; }, body);
  }
  double& max_speed() {
    return std::visit([](auto& b) -> double& { return b.max_speed; }, body);
  }
  bool has_speed_limit() const { return std::isfinite(max_speed()); }
  bool saturates() const {
    return std::visit([](const auto& b) { return b.saturates(); }, body);
  }
  bool moves_as_commanded() const {
    return std::visit([](const auto& b) { return b.moves_as_commanded(); }, body);
  }
  bool has_speed_state() const {
    return std::visit([](const auto& b) { return b.has_speed_state(); }, body);
  }
  bool constrains() const {
    return std::visit([](const auto& b) { return b.constrains(); }, body);
  }
  int state_size(int n) const {
    return std::visit([n](const auto& b) { return b.state_size(n); }, body);
  }
  /// Throws InvalidInput "agent_model.<key>: ..." when the body does not fit n.
  void validate(int n) const {
    std::visit([n](const auto& b) { b.validate(n); }, body);
  }
  /// The linearised closed loop of this body from the single-integrator loop matrix J
  /// (dvec U / dvec X, n rows per agent, agents stacked).
  Eigen::MatrixXd closed_loop_matrix(const Eigen::MatrixXd& J, int n) const {
    return std::visit([&](const auto& b) { return b.closed_loop_matrix(J, n); }, body);
  }
  /// closed_loop_matrix as messages write it, J written `J`: J, or [[0, I], [J, -D]].
  std::string closed_loop_text(std::string_view J) const {
    return std::visit([J](const auto& b) { return b.closed_loop_text(J); }, body);
  }
  /// ‖closed_loop_matrix‖_F from ‖J‖_F (J over `entries` = n m coordinates of `agents` agents).
  double closed_loop_norm(double J, Eigen::Index entries, Eigen::Index agents) const {
    return std::visit([&](const auto& b) { return b.closed_loop_norm(J, entries, agents); }, body);
  }
  /// What the prediction of this body means, for summary.json and `check`; empty for the
  /// paper's unsaturated single integrator.
  std::string prediction_note() const {
    return std::visit([](const auto& b) { return b.prediction_note(); }, body);
  }
  /// A bound on the ranging point's speed |p'| (infinite without one).
  double ranging_speed_bound() const {
    return std::visit([](const auto& b) { return b.ranging_speed_bound(); }, body);
  }
  /// trajectory.csv columns after the estimate.
  std::vector<std::string> state_column_names(int n) const {
    return std::visit([n](const auto& b) { return b.state_column_names(n); }, body);
  }
  int state_column_count(int n) const { return static_cast<int>(state_column_names(n).size()); }

  /// The state whose ranging point is `point` (n), at rest, facing `heading` (radians).
  Eigen::VectorXd initial_state(const Eigen::VectorXd& point, double heading) const {
    Eigen::VectorXd x(state_size(static_cast<int>(point.size())));
    initial_state(point, heading, x);
    return x;
  }
  template <class Point, class State>
  void initial_state(const Eigen::MatrixBase<Point>& point, double heading,
                     const Eigen::MatrixBase<State>& state_out) const noexcept {
    std::visit([&](const auto& b) { b.initial_state(point, heading, state_out); }, body);
  }
  template <class State, class Point>
  void ranging_point(const Eigen::MatrixBase<State>& state,
                     const Eigen::MatrixBase<Point>& point_out) const noexcept {
    std::visit([&](const auto& b) { b.ranging_point(state, point_out); }, body);
  }
  template <class State, class Command, class Derivative>
  void derivative(const Eigen::MatrixBase<State>& state, const Eigen::MatrixBase<Command>& command,
                  const Eigen::MatrixBase<Derivative>& derivative_out) const noexcept {
    std::visit([&](const auto& b) { b.derivative(state, command, derivative_out); }, body);
  }
  /// ranging_point agent by agent (the group form below may keep a cache).
  template <class States, class Points>
  void ranging_points(const Eigen::MatrixBase<States>& states,
                      const Eigen::MatrixBase<Points>& points_out) const noexcept {
    auto& p = const_cast<Eigen::MatrixBase<Points>&>(points_out);
    std::visit(
        [&](const auto& b) {
          for (Eigen::Index k = 0; k < states.cols(); ++k) b.ranging_point(states.col(k), p.col(k));
        },
        body);
  }
  template <class States, class Points, class Cache>
  void ranging_points(const Eigen::MatrixBase<States>& states, const Eigen::MatrixBase<Points>& points_out,
                      const Eigen::MatrixBase<Cache>& cache) const noexcept {
    std::visit([&](const auto& b) { b.ranging_points(states, points_out, cache); }, body);
  }
  template <class States, class Commands, class Derivatives, class Cache>
  void derivatives(const Eigen::MatrixBase<States>& states, const Eigen::MatrixBase<Commands>& commands,
                   const Eigen::MatrixBase<Derivatives>& derivatives_out,
                   const Eigen::MatrixBase<Cache>& cache) const noexcept {
    std::visit([&](const auto& b) { b.derivatives(states, commands, derivatives_out, cache); }, body);
  }
  template <class States, class Commands, class Derivatives>
  void derivatives(const Eigen::MatrixBase<States>& states, const Eigen::MatrixBase<Commands>& commands,
                   const Eigen::MatrixBase<Derivatives>& derivatives_out) const noexcept {
    std::visit([&](const auto& b) { b.derivatives(states, commands, derivatives_out); }, body);
  }
  template <class State>
  void constrain(const Eigen::MatrixBase<State>& state_io) const noexcept {
    std::visit([&](const auto& b) { b.constrain(state_io); }, body);
  }
  template <class State, class Columns>
  void state_columns(const Eigen::MatrixBase<State>& state,
                     const Eigen::MatrixBase<Columns>& columns_out) const noexcept {
    std::visit([&](const auto& b) { b.state_columns(state, columns_out); }, body);
  }
  template <class State>
  double speed(const Eigen::MatrixBase<State>& state) const noexcept {
    return std::visit([&](const auto& b) { return b.speed(state); }, body);
  }
};
static_assert(AgentBody<AgentModel>);

}  // namespace dcoupling
