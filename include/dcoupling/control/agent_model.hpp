#pragma once
/// What an agent's body does with the command u: the one home of each dynamics model
/// (state size, ranging point, derivative, limits, extra output columns). The simulators
/// call these functions and branch on nothing else.
///
///  single-integrator  state x (n):        x' = sat(u, max_speed)                (the paper's)
///  double-integrator  state (x, v) (2n):  x' = v,  v' = u - D v;  |v| <= max_speed
///                     (u is the commanded acceleration; the agent knows v by odometry)
///  unicycle (2-D)     state (x, y, θ):    x' = s cos θ, y' = s sin θ, θ' = ω
///                     The ranging point p = (x, y) + ℓ (cos θ, sin θ) is where the tag sits;
///                     s = u·(cos θ, sin θ), ω = u·(-sin θ, cos θ) / ℓ invert ṗ = u exactly,
///                     then |s| <= max_speed and |ω| <= max_turn_rate clip them.
/// For every model, positions (start, target, equilibrium, final, trajectory x,y[,z]) are
/// those of the ranging point: the estimator and the controller see only p.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "dcoupling/core/argument_checks.hpp"
#include "dcoupling/core/sin_cos.hpp"

namespace dcoupling {

enum class AgentDynamics { single_integrator, double_integrator, unicycle };
struct AgentModel;

/// The unicycle group's hot loops over contiguous columns (AgentModel::ranging_points and
/// derivatives call them), out of line so that they are compiled twice, for the baseline
/// instruction set and AVX2 (chosen when the program starts; no FMA, so both give the same
/// bits), and vectorised: sin_cos_reduced has no branch and no call.
namespace agent_model_detail {
/// states (3 x m) -> points (2 x m), (cos θ_k, sin θ_k) (2 x m). False when some θ_k is
/// beyond sin_cos_reduced's range (or not finite): the caller then redoes the group with sin_cos.
bool unicycle_points_kernel(double offset, const double* states, double* points, double* headings,
                            Eigen::Index m) noexcept;
/// (cos θ_k, sin θ_k) (2 x m), commands (2 x m) -> derivatives (3 x m), by unicycle_rates.
void unicycle_derivatives_kernel(const AgentModel& model, const double* headings, const double* commands,
                                 double* derivatives, Eigen::Index m) noexcept;
}  // namespace agent_model_detail
/// "single-integrator", "double-integrator", "unicycle" (the scenario's and summary's words).
std::string_view to_string(AgentDynamics dynamics);

struct AgentModel {
  AgentDynamics dynamics = AgentDynamics::single_integrator;
  Eigen::MatrixXd damping;  ///< D, n x n (double integrator)
  double offset = 0.0;      ///< ℓ > 0, metres ahead of the axle (unicycle)
  double max_speed = std::numeric_limits<double>::infinity();      ///< |u|, |v| or |s|
  double max_turn_rate = std::numeric_limits<double>::infinity();  ///< |ω|, rad/s (unicycle)

  bool is_single_integrator() const { return dynamics == AgentDynamics::single_integrator; }
  /// The paper's unsaturated single integrator: the state is the ranging point and x' = u.
  bool moves_as_commanded() const { return is_single_integrator() && !saturates(); }
  /// Whether the state holds a velocity (double integrator): converged then also means stopped.
  bool has_speed_state() const { return dynamics == AgentDynamics::double_integrator; }
  bool has_speed_limit() const { return std::isfinite(max_speed); }
  bool saturates() const { return std::isfinite(max_speed) || std::isfinite(max_turn_rate); }

  /// Rows of one agent's state: n, 2n or 3.
  int state_size(int dimension) const;
  /// Throws std::invalid_argument "agent_model.<key>: ..." when the model does not fit n.
  void validate(int dimension) const;

  /// The linearised closed loop of this body from the single-integrator loop matrix J
  /// (dvec U / dvec X, n rows per agent, agents stacked): J itself for the single integrator
  /// and the unicycle (its ranging point obeys p' = u exactly while unsaturated), and
  /// [[0, I], [J, -(I_m ⊗ D)]] over (positions, velocities) for the double integrator.
  Eigen::MatrixXd closed_loop_matrix(const Eigen::MatrixXd& position_loop, int dimension) const;
  /// What the prediction of this body means, for summary.json and `check`; empty for the
  /// paper's unsaturated single integrator.
  std::string prediction_note() const;

  /// trajectory.csv columns after the estimate: vx,vy[,vz] (double integrator), heading
  /// (unicycle, degrees), none (single integrator).
  std::vector<std::string> state_column_names(int dimension) const;
  int state_column_count(int dimension) const;

  /// The state whose ranging point is `point` (n), at rest, facing `heading` (radians).
  Eigen::VectorXd initial_state(const Eigen::VectorXd& point, double heading) const;
  /// The same into state_out (state_size(n)), e.g. a column of the group's state. Never allocates.
  template <class Point, class State>
  void initial_state(const Eigen::MatrixBase<Point>& point, double heading,
                     const Eigen::MatrixBase<State>& state_out) const noexcept {
    auto& x = const_cast<Eigen::MatrixBase<State>&>(state_out);
    if (dynamics == AgentDynamics::unicycle) {
      double s, c;
      sin_cos(heading, s, c);  // the cos/sin ranging_point uses
      x[0] = point[0] - offset * c;
      x[1] = point[1] - offset * s;
      x[2] = heading;
      return;
    }
    x.setZero();
    x.head(point.size()) = point;
  }

  /// p (n) from one agent's state. Never allocates.
  template <class State, class Point>
  void ranging_point(const Eigen::MatrixBase<State>& state,
                     const Eigen::MatrixBase<Point>& point_out) const noexcept {
    auto& p = const_cast<Eigen::MatrixBase<Point>&>(point_out);
    if (dynamics == AgentDynamics::unicycle) {
      double s, c;
      sin_cos(state[2], s, c);
      p[0] = state[0] + offset * c;
      p[1] = state[1] + offset * s;
      return;
    }
    p = state.head(p.size());
  }

  /// state' from one agent's state and command u (n). Never allocates.
  template <class State, class Command, class Derivative>
  void derivative(const Eigen::MatrixBase<State>& state, const Eigen::MatrixBase<Command>& command,
                  const Eigen::MatrixBase<Derivative>& derivative_out) const noexcept {
    auto& dx = const_cast<Eigen::MatrixBase<Derivative>&>(derivative_out);
    const Eigen::Index n = command.size();
    switch (dynamics) {
      case AgentDynamics::single_integrator: {
        dx = command;
        if (std::isfinite(max_speed)) {
          const double speed = dx.norm();
          if (speed > max_speed) dx *= max_speed / speed;
        }
        return;
      }
      case AgentDynamics::double_integrator: {
        if (n == 2) return double_integrator_derivative<2>(state, command, dx);
        if (n == 3) return double_integrator_derivative<3>(state, command, dx);
        dx.head(n) = state.tail(n);
        dx.tail(n) = command;
        dx.tail(n).noalias() -= damping * state.tail(n);
        return;
      }
      case AgentDynamics::unicycle: {
        double s, c;
        sin_cos(state[2], s, c);
        unicycle_derivative(c, s, command, dx);
        return;
      }
    }
  }

  /// The unicycle's (x, y, θ)' from c = cos θ, s = sin θ and u: the inverse of the
  /// offset-point map, then the limits. Never allocates.
  template <class Command, class Derivative>
  void unicycle_derivative(double c, double s, const Eigen::MatrixBase<Command>& command,
                           const Eigen::MatrixBase<Derivative>& derivative_out) const noexcept {
    auto& dx = const_cast<Eigen::MatrixBase<Derivative>&>(derivative_out);
    unicycle_rates(c, s, command[0], command[1], 1.0 / offset, max_speed, max_turn_rate, dx[0], dx[1], dx[2]);
  }
  // The one formula of the per-agent and group forms (plain doubles, so a loop of it vectorises).
  // 1 / offset is passed (a group hoists it: a vector division per agent was a fifth of the kernel).
  static void unicycle_rates(double c, double s, double u0, double u1, double inverse_offset,
                             double max_speed, double max_turn_rate, double& dx0, double& dx1,
                             double& dx2) noexcept {
    double speed = c * u0 + s * u1;
    double turn = (c * u1 - s * u0) * inverse_offset;
    speed = std::clamp(speed, -max_speed, max_speed);
    turn = std::clamp(turn, -max_turn_rate, max_turn_rate);
    dx0 = speed * c;
    dx1 = speed * s;
    dx2 = turn;
  }

  /// ranging_point for every agent: states (state_size x m) -> points (n x m), by blocks where
  /// the body allows (the group step's hot path). Never allocates.
  template <class States, class Points>
  void ranging_points(const Eigen::MatrixBase<States>& states,
                      const Eigen::MatrixBase<Points>& points_out) const noexcept {
    auto& p = const_cast<Eigen::MatrixBase<Points>&>(points_out);
    if (dynamics == AgentDynamics::unicycle) {
      for (Eigen::Index k = 0; k < states.cols(); ++k) ranging_point(states.col(k), p.col(k));
      return;
    }
    // Double integrator: the top half of each column, copied with fixed sizes in 2-D and 3-D
    // (a dynamic-size strided block copy was a seventh of its formation step).
    if (dynamics == AgentDynamics::double_integrator && p.rows() == 2) return copy_top_rows<2>(states, p);
    if (dynamics == AgentDynamics::double_integrator && p.rows() == 3) return copy_top_rows<3>(states, p);
    p = states.topRows(p.rows());
  }
  template <int N, class States, class Points>
  static void copy_top_rows(const Eigen::MatrixBase<States>& states, Points& p) noexcept {
    for (Eigen::Index k = 0; k < states.cols(); ++k)
      p.col(k).template head<N>() = states.col(k).template head<N>();
  }

  /// ranging_points, also keeping the unicycle's (cos θ_k, sin θ_k) in headings_out (2 x m;
  /// untouched for the other bodies) for the derivatives of the same states: one cos/sin
  /// per agent and state instead of two. Never allocates.
  template <class States, class Points, class Headings>
  void ranging_points(const Eigen::MatrixBase<States>& states, const Eigen::MatrixBase<Points>& points_out,
                      const Eigen::MatrixBase<Headings>& headings_out) const noexcept {
    if (dynamics != AgentDynamics::unicycle) return ranging_points(states, points_out);
    auto& p = const_cast<Eigen::MatrixBase<Points>&>(points_out);
    auto& h = const_cast<Eigen::MatrixBase<Headings>&>(headings_out);
    if constexpr (bool(States::Flags & Points::Flags & Headings::Flags & Eigen::DirectAccessBit)) {
      const auto& x = states.derived();
      auto &points = p.derived(), &c_s = h.derived();
      if (x.outerStride() == 3 && points.outerStride() == 2 && c_s.outerStride() == 2 &&
          x.innerStride() == 1 && points.innerStride() == 1 && c_s.innerStride() == 1 &&
          agent_model_detail::unicycle_points_kernel(offset, x.data(), points.data(), c_s.data(),
                                                     states.cols()))
        return;
    }
    // Strided blocks, or a heading beyond sin_cos_reduced's range: agent by agent, the same numbers.
    for (Eigen::Index k = 0; k < states.cols(); ++k) {
      sin_cos(states(2, k), h(1, k), h(0, k));
      p(0, k) = states(0, k) + offset * h(0, k);
      p(1, k) = states(1, k) + offset * h(1, k);
    }
  }

  /// derivatives with the unicycle's (cos θ, sin θ) as ranging_points left them for these
  /// states (the other bodies ignore `headings`). Never allocates.
  template <class States, class Commands, class Derivatives, class Headings>
  void derivatives(const Eigen::MatrixBase<States>& states, const Eigen::MatrixBase<Commands>& commands,
                   const Eigen::MatrixBase<Derivatives>& derivatives_out,
                   const Eigen::MatrixBase<Headings>& headings) const noexcept {
    if (dynamics != AgentDynamics::unicycle) return derivatives(states, commands, derivatives_out);
    auto& dx = const_cast<Eigen::MatrixBase<Derivatives>&>(derivatives_out);
    if constexpr (bool(Commands::Flags & Derivatives::Flags & Headings::Flags & Eigen::DirectAccessBit)) {
      const auto &u = commands.derived(), &h = headings.derived();
      auto& d = dx.derived();
      if (u.outerStride() == 2 && d.outerStride() == 3 && h.outerStride() == 2 && u.innerStride() == 1 &&
          d.innerStride() == 1 && h.innerStride() == 1) {
        agent_model_detail::unicycle_derivatives_kernel(*this, h.data(), u.data(), d.data(), states.cols());
        return;
      }
    }
    for (Eigen::Index k = 0; k < states.cols(); ++k)
      unicycle_derivative(headings(0, k), headings(1, k), commands.col(k), dx.col(k));
  }

  /// derivative for every agent: states, commands (n x m) -> derivatives (state_size x m),
  /// the double integrator as two block operations. Never allocates.
  template <class States, class Commands, class Derivatives>
  void derivatives(const Eigen::MatrixBase<States>& states, const Eigen::MatrixBase<Commands>& commands,
                   const Eigen::MatrixBase<Derivatives>& derivatives_out) const noexcept {
    auto& dx = const_cast<Eigen::MatrixBase<Derivatives>&>(derivatives_out);
    if (dynamics == AgentDynamics::double_integrator) {
      const Eigen::Index n = commands.rows();
      if (n == 2) return double_integrator_derivatives<2>(states, commands, dx);
      if (n == 3) return double_integrator_derivatives<3>(states, commands, dx);
      dx.topRows(n) = states.bottomRows(n);
      dx.bottomRows(n) = commands;
      dx.bottomRows(n).noalias() -= damping * states.bottomRows(n);
      return;
    }
    for (Eigen::Index k = 0; k < states.cols(); ++k) derivative(states.col(k), commands.col(k), dx.col(k));
  }

  /// The double integrator's group derivative in the planar and spatial cases: x' = v,
  /// v' = u - D v agent by agent with a fixed-size D (the same products and sums as the
  /// dynamic form, without a general matrix product's packing). Never allocates.
  template <int N, class States, class Commands, class Derivatives>
  void double_integrator_derivatives(const Eigen::MatrixBase<States>& states,
                                     const Eigen::MatrixBase<Commands>& commands,
                                     Derivatives& dx) const noexcept {
    const Eigen::Matrix<double, N, N> D = damping;
    for (Eigen::Index k = 0; k < states.cols(); ++k)
      double_integrator_step<N>(D, states.col(k), commands.col(k), dx.col(k));
  }
  template <int N, class State, class Command, class Derivative>
  void double_integrator_derivative(const Eigen::MatrixBase<State>& state,
                                    const Eigen::MatrixBase<Command>& command,
                                    Derivative& dx) const noexcept {
    const Eigen::Matrix<double, N, N> D = damping;
    double_integrator_step<N>(D, state, command, dx);
  }
  // One agent: (x, v)' = (v, u - D v), the same arithmetic for the per-agent and group forms.
  template <int N, class State, class Command, class Derivative>
  static void double_integrator_step(const Eigen::Matrix<double, N, N>& D, const State& state,
                                     const Command& command, Derivative&& dx) noexcept {
    // Fixed-size copies: a dynamic-size operand would make Eigen evaluate D v into a heap temporary.
    const Eigen::Matrix<double, N, 1> v = state.template tail<N>(), u = command;
    dx.template head<N>() = v;
    dx.template tail<N>() = u - D * v;
  }

  /// True when constrain() can change a state (a double integrator with a speed limit).
  bool constrains() const { return dynamics == AgentDynamics::double_integrator && std::isfinite(max_speed); }

  /// After every step: the double integrator's velocity clipped to max_speed (a velocity
  /// limit acting between steps, as a motor controller's would). Never allocates.
  template <class State>
  void constrain(const Eigen::MatrixBase<State>& state_io) const noexcept {
    if (dynamics != AgentDynamics::double_integrator || !std::isfinite(max_speed)) return;
    auto& x = const_cast<Eigen::MatrixBase<State>&>(state_io);
    const Eigen::Index n = x.size() / 2;
    const double speed = x.tail(n).norm();
    if (speed > max_speed) x.tail(n) *= max_speed / speed;
  }

  /// The values of state_column_names for one agent. Never allocates.
  template <class State, class Columns>
  void state_columns(const Eigen::MatrixBase<State>& state,
                     const Eigen::MatrixBase<Columns>& columns_out) const noexcept {
    auto& out = const_cast<Eigen::MatrixBase<Columns>&>(columns_out);
    if (dynamics == AgentDynamics::double_integrator) out = state.tail(out.size());
    // Heading wrapped to [-180, 180] degrees.
    if (dynamics == AgentDynamics::unicycle)
      out[0] = std::remainder(state[2], 2.0 * 3.14159265358979323846) * (180.0 / 3.14159265358979323846);
  }

  /// |v| of one agent (0 unless double integrator): convergence also asks the agent to stop.
  template <class State>
  double speed(const Eigen::MatrixBase<State>& state) const noexcept {
    if (dynamics != AgentDynamics::double_integrator) return 0.0;
    return state.tail(state.size() / 2).norm();
  }
};

/// What the group simulator (sim/formation_loop.hpp) asks of a body, per agent and for the
/// group (columns = agents; `cache` a 2 x m scratch that ranging_points may fill and derivatives
/// of the same states read, as AgentModel keeps the unicycle's cos/sin). AgentModel, the
/// library's three bodies, is one; a body defined outside the library can be another
/// (tests/extension/toy_body.hpp). None of these may allocate or throw but validate.
template <class B>
concept AgentBody = requires(const B& body, int n, const Eigen::MatrixXd& states, Eigen::MatrixXd& out,
                             Eigen::MatrixXd& cache, const Eigen::VectorXd& point, double heading) {
  body.validate(n);  ///< throws InvalidInput when the body does not fit n-D
  { body.state_size(n) } -> std::same_as<int>;
  { body.state_column_names(n) } -> std::same_as<std::vector<std::string>>;
  { body.moves_as_commanded() } -> std::same_as<bool>;
  { body.has_speed_state() } -> std::same_as<bool>;
  { body.constrains() } -> std::same_as<bool>;
  body.initial_state(point, heading, out.col(0));
  body.ranging_points(states, out, cache);
  body.derivatives(states, states, out, cache);
  body.derivatives(states, states, out);
  body.constrain(out.col(0));
  body.state_columns(states.col(0), out.col(0));
  { body.speed(states.col(0)) } -> std::same_as<double>;
};
static_assert(AgentBody<AgentModel>);

}  // namespace dcoupling
