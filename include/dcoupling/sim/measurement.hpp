#pragma once
/// Range measurement models: exact, d + U[-eps, eps] (the paper's omega_eps), d + N(0, sigma^2),
/// and two faults of real radios on top: NLOS outliers (a range reads long by U[lo, hi]) and
/// dropouts (a range does not arrive; it is NaN in the measured vector).
#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <type_traits>

#include "dcoupling/core/argument_checks.hpp"
#include "dcoupling/core/random.hpp"

namespace dcoupling {

struct NoiseModel {
  enum class Kind { none, uniform, gaussian };
  Kind kind = Kind::none;
  double magnitude = 0.0;            ///< eps for uniform, sigma for gaussian
  double dropout = 0.0;              ///< probability in [0, 1) that one range is missing at a sample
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
};

/// values[i] = sqrt(values[i]) for i < count, with the widest vectors the CPU has (bit for bit
/// the same as std::sqrt in every case: the square root is correctly rounded). Never allocates.
void sqrt_in_place(double* values, Eigen::Index count) noexcept;

/// d[j] += rng.uniform(lo, hi) for j = 0 .. count-1, one draw each in order: the same bits and
/// the same generator state after as that loop, 8 ranges at a time where the CPU has AVX-512.
/// Never allocates.
void add_uniform_noise(Rng& rng, double lo, double hi, double* d, Eigen::Index count) noexcept;

/// The faults of the measured ranges d (every entry but `skip`), after the noise. First the
/// outliers, range by range in index order: one draw decides whether it is NLOS, one more
/// gives its excess U[lo, hi]. Then the dropouts, by geometric skipping: the number of ranges
/// that arrive before the next lost one is Geometric(p), P(G >= k) = (1 - p)^k, drawn by
/// inversion G = floor(log U / log(1 - p)) from U = ((next() >> 11) + 1) 2^-53 on (0, 1]; a
/// lost range becomes NaN, and the draws stop at the first gap past the last range. So each
/// range is lost with probability p, independently of the others, for one generator step
/// per lost range plus one per call (not one per range). `lost_out` (room for d.size()
/// entries, or nullptr) receives the lost indices, ascending; returns how many were lost.
/// mark_lost = false (only with lost_out) leaves the lost entries as measured instead of NaN,
/// for a caller that reads the list (RangeSubsetEstimator's sums then run over every entry).
/// A fault that is off draws nothing, so scenarios without faults keep their random stream.
/// Never allocates.
template <class Distances>
Eigen::Index apply_range_faults(const NoiseModel& noise, Rng& rng, Distances& d, Eigen::Index skip,
                                int* lost_out = nullptr, bool mark_lost = true) noexcept {
  const Eigen::Index count = d.size();
  if (noise.outlier_probability > 0.0)
    for (Eigen::Index i = 0; i < count; ++i)
      if (i != skip && rng.uniform01() < noise.outlier_probability)
        d[i] += rng.uniform(noise.outlier_low, noise.outlier_high);
  if (!(noise.dropout > 0.0)) return 0;
  const bool skips = skip >= 0 && skip < count;
  const Eigen::Index ranges = count - (skips ? 1 : 0);    // the measured ranges, numbered 0.. past `skip`
  const double scale = 1.0 / std::log1p(-noise.dropout);  // < 0
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Eigen::Index lost = 0;
  for (Eigen::Index r = -1;;) {  // r: the last lost range
    const double u = static_cast<double>((rng.next() >> 11) + 1) * 0x1.0p-53;
    // >= 0; +inf or NaN only for p below ~1e-308 (`scale` overflows): then nothing is lost.
    const double gap = std::log(u) * scale;
    if (!(gap < static_cast<double>(ranges - 1 - r))) break;
    r += static_cast<Eigen::Index>(gap) + 1;
    const Eigen::Index i = skips && r >= skip ? r + 1 : r;
    if (mark_lost || !lost_out) d[i] = nan;
    if (lost_out) lost_out[lost] = static_cast<int>(i);
    ++lost;
  }
  return lost;
}

/// distances_out[i] = |x - a_i| + noise (+ an outlier's excess, or NaN for a dropout), a_i the columns of
/// `anchors` (n x p). Returns the number of lost ranges, their indices in `lost_out` when given (see
/// apply_range_faults). Never allocates.
template <class Position, class Distances>
Eigen::Index measure_distances(const Eigen::MatrixXd& anchors, const Eigen::MatrixBase<Position>& x,
                               const NoiseModel& noise, Rng& rng,
                               const Eigen::MatrixBase<Distances>& distances_out,
                               int* lost_out = nullptr) noexcept {
  DCOUPLING_CHECK_ARGUMENT_SIZE(x.size(), anchors.rows());
  DCOUPLING_CHECK_ARGUMENT_SIZE(distances_out.size(), anchors.cols());
  auto& d = const_cast<Eigen::MatrixBase<Distances>&>(distances_out);
  for (Eigen::Index i = 0; i < anchors.cols(); ++i) d[i] = (x - anchors.col(i)).norm() + noise.sample(rng);
  // Faults after every range's noise, so enabling them leaves the noise draws as they were.
  return noise.has_range_faults() ? apply_range_faults(noise, rng, d.derived(), -1, lost_out) : 0;
}

/// Agent k's ranges to every agent of the group X (n x m): distances_out[j] = |x_k - x_j| +
/// noise for j != k, one draw each in order j = 0, 1, ...; distances_out[k] = 0 exactly (its
/// distance to itself is not a measurement). Then, with faults enabled, apply_range_faults on
/// every j != k: returns the number of lost ranges, their indices in `lost_out` when given
/// (mark_lost: see apply_range_faults). Never allocates.
template <class Positions, class Distances>
Eigen::Index measure_agent_distances(const Eigen::MatrixBase<Positions>& positions, Eigen::Index agent,
                                     const NoiseModel& noise, Rng& rng,
                                     const Eigen::MatrixBase<Distances>& distances_out,
                                     int* lost_out = nullptr, bool mark_lost = true) noexcept {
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
  using Vector = std::decay_t<decltype(d)>;
  constexpr bool contiguous = static_cast<bool>(Eigen::internal::traits<Vector>::Flags & Eigen::DirectAccessBit) &&
                              Vector::InnerStrideAtCompileTime == 1;
  if constexpr (contiguous)
    sqrt_in_place(d.data(), m);  // the floor of path (b): m square roots, 4-8 at a time where the CPU can
  else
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
  } else if constexpr (contiguous) {
    if (noise.kind == NoiseModel::Kind::uniform) {
      add_uniform_noise(rng, -eps, eps, d.data(), agent);
      add_uniform_noise(rng, -eps, eps, d.data() + agent + 1, m - agent - 1);
    } else {
      add_noise([&] { return noise.sample(rng); });
    }
  } else if (noise.kind == NoiseModel::Kind::uniform) {
    add_noise([&] { return rng.uniform(-eps, eps); });
  } else {
    add_noise([&] { return noise.sample(rng); });
  }
  // Faults after all the noise draws (the agent's own entry never drops out: it is no measurement).
  return noise.has_range_faults() ? apply_range_faults(noise, rng, d, agent, lost_out, mark_lost) : 0;
}

}  // namespace dcoupling
