#pragma once
/// Range measurement models: exact, d + U[-eps, eps] (the paper's omega_eps), d + N(0, sigma^2),
/// and two faults of real radios on top: NLOS outliers (a range reads long by U[lo, hi]) and
/// dropouts (a range does not arrive; it is NaN in the measured vector).
#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "dcoupling/core/argument_checks.hpp"
#include "dcoupling/core/random.hpp"

namespace dcoupling {

struct NoiseModel {
  enum class Kind { none, uniform, gaussian };
  Kind kind = Kind::none;
  double magnitude = 0.0;  ///< eps for uniform, sigma for gaussian
  double dropout = 0.0;    ///< probability in [0, 1) that one range is missing at a sample
  double outlier_probability = 0.0;  ///< probability in [0, 1] that one range is an NLOS outlier
  double outlier_low = 0.0, outlier_high = 0.0;  ///< an outlier reads d + noise + U[lo, hi], 0 <= lo <= hi

  static NoiseModel exact() { return {}; }
  static NoiseModel uniform(double eps) { return {Kind::uniform, eps}; }
  static NoiseModel gaussian(double sigma) { return {Kind::gaussian, sigma}; }

  /// Throws InvalidInput (field "noise") for a magnitude, probability or outlier range out of bounds.
  void validate() const;
  /// No additive error (says nothing of dropouts and outliers: see has_range_faults).
  bool is_exact() const { return kind == Kind::none || magnitude == 0.0; }
  /// Dropouts or outliers enabled: each measured range then takes extra draws, after the noise.
  bool has_range_faults() const { return dropout > 0.0 || outlier_probability > 0.0; }
  /// Every range arrives exact: the simulators may take their noise-free fast paths.
  bool is_ideal() const { return is_exact() && !has_range_faults(); }
  /// Empty without faults; otherwise says what the linear prediction describes.
  std::string prediction_scope() const;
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

  /// lost iff a 32-bit draw < this: the dropout probability resolved to 2^-32.
  std::uint64_t dropout_threshold() const noexcept {
    return static_cast<std::uint64_t>(std::ldexp(dropout, 32));
  }
};

/// The faults of the measured ranges d (every entry but `skip`), after the noise. First the
/// outliers, range by range in index order: one draw decides whether it is NLOS, one more
/// gives its excess U[lo, hi]. Then the dropouts: one 32-bit draw per range, two per
/// generator step (low half first, a step per two ranges of the call), a lost range
/// becomes NaN. A fault that is off draws nothing, so scenarios without faults keep their
/// random stream. Never allocates.
template <class Distances>
void apply_range_faults(const NoiseModel& noise, Rng& rng, Distances& d, Eigen::Index skip) noexcept {
  const Eigen::Index count = d.size();
  if (noise.outlier_probability > 0.0)
    for (Eigen::Index i = 0; i < count; ++i)
      if (i != skip && rng.uniform01() < noise.outlier_probability)
        d[i] += rng.uniform(noise.outlier_low, noise.outlier_high);
  if (!(noise.dropout > 0.0)) return;
  const std::uint64_t threshold = noise.dropout_threshold();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // A local copy keeps the generator's state in registers (the stores into d would
  // otherwise make the compiler reload it every range).
  Rng local = rng;
  double* const out = d.data();
  std::uint64_t bits = 0;
  bool half = false;  // the high half of `bits` is still unused
  for (Eigen::Index i = 0; i < count; ++i) {
    if (i == skip) continue;
    if (!half) bits = local.next();
    const std::uint64_t draw = half ? bits >> 32 : bits & 0xFFFFFFFFu;
    half = !half;
    out[i] = draw < threshold ? nan : out[i];  // a select, not a branch: dropouts are random
  }
  rng = local;
}

/// distances_out[i] = |x - a_i| + noise (+ an outlier's excess, or NaN for a dropout), a_i the columns of `anchors` (n x p). Never allocates.
template <class Position, class Distances>
void measure_distances(const Eigen::MatrixXd& anchors, const Eigen::MatrixBase<Position>& x, const NoiseModel& noise,
                       Rng& rng, const Eigen::MatrixBase<Distances>& distances_out) noexcept {
  DCOUPLING_CHECK_ARGUMENT_SIZE(x.size(), anchors.rows());
  DCOUPLING_CHECK_ARGUMENT_SIZE(distances_out.size(), anchors.cols());
  auto& d = const_cast<Eigen::MatrixBase<Distances>&>(distances_out);
  for (Eigen::Index i = 0; i < anchors.cols(); ++i) d[i] = (x - anchors.col(i)).norm() + noise.sample(rng);
  // Faults after every range's noise, so enabling them leaves the noise draws as they were.
  if (noise.has_range_faults()) apply_range_faults(noise, rng, d.derived(), -1);
}

/// Agent k's ranges to every agent of the group X (n x m): distances_out[j] = |x_k - x_j| +
/// noise for j != k, one draw each in order j = 0, 1, ...; distances_out[k] = 0 exactly (its
/// distance to itself is not a measurement). Then, with faults enabled, apply_range_faults on
/// every j != k. Never allocates.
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
  // One draw per measured range, in order, none for the agent itself.
  auto add_noise = [&](auto draw) {
    for (Eigen::Index j = 0; j < agent; ++j) d[j] += draw();
    for (Eigen::Index j = agent + 1; j < m; ++j) d[j] += draw();
  };
  const double eps = noise.magnitude;
  if (noise.is_exact()) {
    // no additive error: no draw
  } else if (noise.kind == NoiseModel::Kind::uniform) {
    add_noise([&] { return rng.uniform(-eps, eps); });
  } else {
    add_noise([&] { return noise.sample(rng); });
  }
  // Faults after all the noise draws (the agent's own entry never drops out: it is no measurement).
  if (noise.has_range_faults()) apply_range_faults(noise, rng, d, agent);
}

}  // namespace dcoupling
