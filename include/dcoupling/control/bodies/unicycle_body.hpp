#pragma once
/// A wheeled robot (2-D): state (x, y, θ), x' = s cos θ, y' = s sin θ, θ' = ω. The ranging
/// point p = (x, y) + ℓ (cos θ, sin θ) is where the tag sits; s = u·(cos θ, sin θ),
/// ω = u·(-sin θ, cos θ) / ℓ invert ṗ = u exactly, then |s| <= max_speed and
/// |ω| <= max_turn_rate clip them.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <string_view>
#include <vector>

#include "dcoupling/control/agent_body.hpp"
#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"
#include "dcoupling/core/sin_cos.hpp"

namespace dcoupling {

struct UnicycleBody;

/// The unicycle group's hot loops over contiguous columns (ranging_points and derivatives call
/// them), out of line (src/control/agent_model.cpp) so that they are compiled twice, for the
/// baseline instruction set and AVX2 (chosen when the program starts; no FMA, so both give the
/// same bits), and vectorised: sin_cos_reduced has no branch and no call.
namespace agent_model_detail {
/// states (3 x m) -> points (2 x m), (cos θ_k, sin θ_k) (2 x m). False when some θ_k is
/// beyond sin_cos_reduced's range (or not finite): the caller then redoes the group with sin_cos.
bool unicycle_points_kernel(double offset, const double* states, double* points, double* headings,
                            Eigen::Index m) noexcept;
/// (cos θ_k, sin θ_k) (2 x m), commands (2 x m) -> derivatives (3 x m), by unicycle_rates.
void unicycle_derivatives_kernel(const UnicycleBody& body, const double* headings, const double* commands,
                                 double* derivatives, Eigen::Index m) noexcept;
}  // namespace agent_model_detail

struct UnicycleBody {
  static constexpr std::string_view name = "unicycle";
  double offset = 0.0;                                             ///< ℓ > 0, metres ahead of the axle
  double max_speed = std::numeric_limits<double>::infinity();      ///< |s|
  double max_turn_rate = std::numeric_limits<double>::infinity();  ///< |ω|, rad/s

  bool saturates() const { return std::isfinite(max_speed) || std::isfinite(max_turn_rate); }
  bool moves_as_commanded() const { return false; }
  bool has_speed_state() const { return false; }
  bool constrains() const { return false; }
  int state_size(int) const { return 3; }
  void validate(int n) const {
    if (!(max_speed > 0.0)) throw InvalidInput("agent_model.max_speed", "a speed > 0", value_text(max_speed));
    if (!(max_turn_rate > 0.0))
      throw InvalidInput("agent_model.max_turn_rate", "a rate > 0", value_text(max_turn_rate));
    if (n != 2)
      throw InvalidInput("agent_model.dynamics", "a 2-D scenario for unicycle", value_text(n) + "-D");
    if (!(offset > 0.0) || !std::isfinite(offset))
      throw InvalidInput("agent_model.offset",
                         "a finite offset > 0 (the ranging point ahead of the axle; 0 makes the point "
                         "uncontrollable sideways)",
                         value_text(offset));
  }
  /// J itself: the ranging point obeys p' = u exactly while unsaturated.
  Eigen::MatrixXd closed_loop_matrix(const Eigen::MatrixXd& J, int) const { return J; }
  std::string closed_loop_text(std::string_view J) const { return std::string(J); }
  double closed_loop_norm(double J, Eigen::Index, Eigen::Index) const { return J; }
  std::string prediction_note() const {
    return saturation_note(
        saturates(),
        "unicycle: the prediction of its ranging point, which follows the single-integrator "
        "loop p' = u exactly while unsaturated");
  }
  /// sqrt(max_speed² + (ℓ max_turn_rate)²); infinite without both bounds.
  double ranging_speed_bound() const {
    if (!std::isfinite(max_speed) || !std::isfinite(max_turn_rate))
      return std::numeric_limits<double>::infinity();
    return std::hypot(max_speed, offset * max_turn_rate);
  }
  /// heading (degrees).
  std::vector<std::string> state_column_names(int) const { return {"heading"}; }

  template <class Point, class State>
  void initial_state(const Eigen::MatrixBase<Point>& point, double heading,
                     const Eigen::MatrixBase<State>& state_out) const noexcept {
    auto& x = const_cast<Eigen::MatrixBase<State>&>(state_out);
    double s, c;
    sin_cos(heading, s, c);  // the cos/sin ranging_point uses
    x[0] = point[0] - offset * c;
    x[1] = point[1] - offset * s;
    x[2] = heading;
  }
  template <class State, class Point>
  void ranging_point(const Eigen::MatrixBase<State>& state,
                     const Eigen::MatrixBase<Point>& point_out) const noexcept {
    auto& p = const_cast<Eigen::MatrixBase<Point>&>(point_out);
    double s, c;
    sin_cos(state[2], s, c);
    p[0] = state[0] + offset * c;
    p[1] = state[1] + offset * s;
  }
  template <class State, class Command, class Derivative>
  void derivative(const Eigen::MatrixBase<State>& state, const Eigen::MatrixBase<Command>& command,
                  const Eigen::MatrixBase<Derivative>& derivative_out) const noexcept {
    double s, c;
    sin_cos(state[2], s, c);
    derivative(c, s, command, derivative_out);
  }
  /// (x, y, θ)' from c = cos θ, s = sin θ and u: the inverse of the offset-point map, then the limits.
  template <class Command, class Derivative>
  void derivative(double c, double s, const Eigen::MatrixBase<Command>& command,
                  const Eigen::MatrixBase<Derivative>& derivative_out) const noexcept {
    auto& dx = const_cast<Eigen::MatrixBase<Derivative>&>(derivative_out);
    rates(c, s, command[0], command[1], 1.0 / offset, max_speed, max_turn_rate, dx[0], dx[1], dx[2]);
  }
  // The one formula of the per-agent and group forms (plain doubles, so a loop of it vectorises).
  // 1 / offset is passed (a group hoists it: a vector division per agent was a fifth of the kernel).
  static void rates(double c, double s, double u0, double u1, double inverse_offset, double max_speed,
                    double max_turn_rate, double& dx0, double& dx1, double& dx2) noexcept {
    double speed = c * u0 + s * u1;
    double turn = (c * u1 - s * u0) * inverse_offset;
    speed = std::clamp(speed, -max_speed, max_speed);
    turn = std::clamp(turn, -max_turn_rate, max_turn_rate);
    dx0 = speed * c;
    dx1 = speed * s;
    dx2 = turn;
  }

  /// The points, keeping (cos θ_k, sin θ_k) in `cache` (2 x m) for the derivatives of the same
  /// states: one cos/sin per agent and state instead of two.
  template <class States, class Points, class Cache>
  void ranging_points(const Eigen::MatrixBase<States>& states, const Eigen::MatrixBase<Points>& points_out,
                      const Eigen::MatrixBase<Cache>& cache) const noexcept {
    auto& p = const_cast<Eigen::MatrixBase<Points>&>(points_out);
    auto& h = const_cast<Eigen::MatrixBase<Cache>&>(cache);
    if constexpr (bool(States::Flags & Points::Flags & Cache::Flags & Eigen::DirectAccessBit)) {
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
  /// The derivatives with (cos θ, sin θ) as ranging_points left them in `cache` for these states.
  template <class States, class Commands, class Derivatives, class Cache>
  void derivatives(const Eigen::MatrixBase<States>& states, const Eigen::MatrixBase<Commands>& commands,
                   const Eigen::MatrixBase<Derivatives>& derivatives_out,
                   const Eigen::MatrixBase<Cache>& cache) const noexcept {
    auto& dx = const_cast<Eigen::MatrixBase<Derivatives>&>(derivatives_out);
    if constexpr (bool(Commands::Flags & Derivatives::Flags & Cache::Flags & Eigen::DirectAccessBit)) {
      const auto &u = commands.derived(), &h = cache.derived();
      auto& d = dx.derived();
      if (u.outerStride() == 2 && d.outerStride() == 3 && h.outerStride() == 2 && u.innerStride() == 1 &&
          d.innerStride() == 1 && h.innerStride() == 1) {
        agent_model_detail::unicycle_derivatives_kernel(*this, h.data(), u.data(), d.data(), states.cols());
        return;
      }
    }
    for (Eigen::Index k = 0; k < states.cols(); ++k)
      derivative(cache(0, k), cache(1, k), commands.col(k), dx.col(k));
  }
  template <class States, class Commands, class Derivatives>
  void derivatives(const Eigen::MatrixBase<States>& states, const Eigen::MatrixBase<Commands>& commands,
                   const Eigen::MatrixBase<Derivatives>& derivatives_out) const noexcept {
    auto& dx = const_cast<Eigen::MatrixBase<Derivatives>&>(derivatives_out);
    for (Eigen::Index k = 0; k < states.cols(); ++k) derivative(states.col(k), commands.col(k), dx.col(k));
  }
  template <class State>
  void constrain(const Eigen::MatrixBase<State>&) const noexcept {}
  /// The heading wrapped to [-180, 180] degrees.
  template <class State, class Columns>
  void state_columns(const Eigen::MatrixBase<State>& state,
                     const Eigen::MatrixBase<Columns>& columns_out) const noexcept {
    auto& out = const_cast<Eigen::MatrixBase<Columns>&>(columns_out);
    out[0] = std::remainder(state[2], 2.0 * std::numbers::pi) * (180.0 / std::numbers::pi);
  }
  template <class State>
  double speed(const Eigen::MatrixBase<State>&) const noexcept {
    return 0.0;
  }
};
static_assert(AgentBodyClass<UnicycleBody>);

}  // namespace dcoupling
