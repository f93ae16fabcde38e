#pragma once
// A body written outside the library: a car-like vehicle, the unicycle (state x, y, θ; the tag
// ℓ ahead of the axle) that cannot turn tighter than a radius R: |ω| <= |s| / R, so a car at
// rest cannot turn on the spot. It leaves the unicycle's arithmetic to the library's body and
// adds the one limit, which the tests check step by step on the recorded path.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "dcoupling/control/agent_model.hpp"
#include "dcoupling/core/invalid_input.hpp"

namespace toy {

class CarBody {
 public:
  /// offset ℓ > 0 (m), min_turn_radius R >= 0 (m; 0: no limit, the library's unicycle).
  explicit CarBody(double offset = 0.1, double min_turn_radius = 0.0, double max_speed = INFINITY)
      : unicycle_{offset, max_speed}, radius_(min_turn_radius) {}

  void validate(int n) const {
    unicycle_.validate(n);
    if (!(radius_ >= 0.0) || !std::isfinite(radius_))
      throw dcoupling::InvalidInput("agent_model.min_turn_radius", "a finite radius >= 0",
                                    std::to_string(radius_));
  }
  int state_size(int n) const { return unicycle_.state_size(n); }
  std::vector<std::string> state_column_names(int n) const { return unicycle_.state_column_names(n); }
  bool moves_as_commanded() const { return false; }
  bool has_speed_state() const { return false; }
  bool constrains() const { return false; }
  double min_turn_radius() const { return radius_; }

  template <class Point, class State>
  void initial_state(const Eigen::MatrixBase<Point>& point, double heading,
                     const Eigen::MatrixBase<State>& state_out) const noexcept {
    unicycle_.initial_state(point, heading, state_out);
  }
  template <class States, class Points, class Cache>
  void ranging_points(const Eigen::MatrixBase<States>& states, const Eigen::MatrixBase<Points>& points_out,
                      const Eigen::MatrixBase<Cache>& cache) const noexcept {
    unicycle_.ranging_points(states, points_out, cache);
  }
  template <class States, class Commands, class Derivatives, class Cache>
  void derivatives(const Eigen::MatrixBase<States>& states, const Eigen::MatrixBase<Commands>& commands,
                   const Eigen::MatrixBase<Derivatives>& derivatives_out,
                   const Eigen::MatrixBase<Cache>& cache) const noexcept {
    unicycle_.derivatives(states, commands, derivatives_out, cache);
    limit_turn(derivatives_out);
  }
  template <class States, class Commands, class Derivatives>
  void derivatives(const Eigen::MatrixBase<States>& states, const Eigen::MatrixBase<Commands>& commands,
                   const Eigen::MatrixBase<Derivatives>& derivatives_out) const noexcept {
    unicycle_.derivatives(states, commands, derivatives_out);
    limit_turn(derivatives_out);
  }
  template <class State>
  void constrain(const Eigen::MatrixBase<State>&) const noexcept {}
  template <class State, class Columns>
  void state_columns(const Eigen::MatrixBase<State>& state,
                     const Eigen::MatrixBase<Columns>& columns_out) const noexcept {
    unicycle_.state_columns(state, columns_out);
  }
  template <class State>
  double speed(const Eigen::MatrixBase<State>&) const noexcept {
    return 0.0;
  }

 private:
  // (x, y, θ)' per column: |θ'| <= |s| / R with |s| = |(x', y')|.
  template <class Derivatives>
  void limit_turn(const Eigen::MatrixBase<Derivatives>& derivatives_out) const noexcept {
    if (radius_ == 0.0) return;
    auto& dx = const_cast<Eigen::MatrixBase<Derivatives>&>(derivatives_out);
    for (Eigen::Index k = 0; k < dx.cols(); ++k) {
      const double bound = std::hypot(dx(0, k), dx(1, k)) / radius_;
      dx(2, k) = std::clamp(dx(2, k), -bound, bound);
    }
  }

  dcoupling::UnicycleBody unicycle_;
  double radius_;
};
static_assert(dcoupling::AgentBody<CarBody>);

}  // namespace toy
