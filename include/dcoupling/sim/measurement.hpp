#pragma once
/// Range measurement models: exact, d + U[-eps, eps] (the paper's omega_eps), d + N(0, sigma^2).
#include <Eigen/Core>
#include <string>

#include "dcoupling/core/argument_checks.hpp"
#include "dcoupling/core/random.hpp"

namespace dcoupling {

struct NoiseModel {
  enum class Kind { none, uniform, gaussian };
  Kind kind = Kind::none;
  double magnitude = 0.0;  ///< eps for uniform, sigma for gaussian

  static NoiseModel exact() { return {}; }
  static NoiseModel uniform(double eps) { return {Kind::uniform, eps}; }
  static NoiseModel gaussian(double sigma) { return {Kind::gaussian, sigma}; }

  bool is_valid(std::string* why) const;
  bool is_exact() const { return kind == Kind::none || magnitude == 0.0; }
  /// One additive error sample.
  double sample(Rng& rng) const noexcept {
    switch (kind) {
      case Kind::none: return 0.0;
      case Kind::uniform: return rng.uniform(-magnitude, magnitude);
      case Kind::gaussian: return magnitude * rng.normal();
    }
    return 0.0;
  }
  std::string name() const;
};

/// distances_out[i] = |x - a_i| + noise, a_i the columns of `anchors` (n x p). Never allocates.
template <class Position, class Distances>
void measure_distances(const Eigen::MatrixXd& anchors, const Eigen::MatrixBase<Position>& x, const NoiseModel& noise,
                       Rng& rng, const Eigen::MatrixBase<Distances>& distances_out) noexcept {
  DCOUPLING_CHECK_ARGUMENT_SIZE(x.size(), anchors.rows());
  DCOUPLING_CHECK_ARGUMENT_SIZE(distances_out.size(), anchors.cols());
  auto& d = const_cast<Eigen::MatrixBase<Distances>&>(distances_out);
  for (Eigen::Index i = 0; i < anchors.cols(); ++i) d[i] = (x - anchors.col(i)).norm() + noise.sample(rng);
}

/// Agent k's ranges to every agent of the group X (n x m): distances_out[j] = |x_k - x_j| +
/// noise for j != k, one draw each in order j = 0, 1, ...; distances_out[k] = 0 exactly (its
/// distance to itself is not a measurement). Never allocates.
template <class Positions, class Distances>
void measure_agent_distances(const Eigen::MatrixBase<Positions>& positions, Eigen::Index agent,
                             const NoiseModel& noise, Rng& rng,
                             const Eigen::MatrixBase<Distances>& distances_out) noexcept {
  DCOUPLING_CHECK_ARGUMENT_SIZE(distances_out.size(), positions.cols());
  auto& d = const_cast<Eigen::MatrixBase<Distances>&>(distances_out).derived();
  const auto& X = positions.derived();
  const Eigen::Index m = X.cols();
  // Squared distances first (plain loops for the planar and spatial cases), then one
  // vectorised square root over the column: this loop is the floor of the O(m^2) path (b).
  if (X.rows() == 2) {
    const double x0 = X(0, agent), x1 = X(1, agent);
    for (Eigen::Index j = 0; j < m; ++j) {
      const double e0 = x0 - X(0, j), e1 = x1 - X(1, j);
      d[j] = e0 * e0 + e1 * e1;
    }
  } else if (X.rows() == 3) {
    const double x0 = X(0, agent), x1 = X(1, agent), x2 = X(2, agent);
    for (Eigen::Index j = 0; j < m; ++j) {
      const double e0 = x0 - X(0, j), e1 = x1 - X(1, j), e2 = x2 - X(2, j);
      d[j] = e0 * e0 + e1 * e1 + e2 * e2;
    }
  } else {
    for (Eigen::Index j = 0; j < m; ++j) d[j] = (X.col(agent) - X.col(j)).squaredNorm();
  }
  d.array() = d.array().sqrt();
  d[agent] = 0.0;
  if (noise.is_exact()) return;
  // One draw per measured range, in order, none for the agent itself.
  auto add_noise = [&](auto draw) {
    for (Eigen::Index j = 0; j < agent; ++j) d[j] += draw();
    for (Eigen::Index j = agent + 1; j < m; ++j) d[j] += draw();
  };
  const double eps = noise.magnitude;
  if (noise.kind == NoiseModel::Kind::uniform)
    add_noise([&] { return rng.uniform(-eps, eps); });
  else
    add_noise([&] { return noise.sample(rng); });
}

}  // namespace dcoupling
