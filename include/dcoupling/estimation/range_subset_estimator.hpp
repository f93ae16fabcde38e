#pragma once
/// The distance-coupled estimate from the ranges that arrived (dropouts).
///
/// A missing range is NaN in the measured vector. The estimate is eq:distance-coupled_position
/// with the pair set restricted to the pairs whose two ranges arrived: x = K_S (h_S - b_S),
/// K_S built from those rows of A alone. With fewer than n + 1 arrived ranges, or arrived
/// anchors that do not span n-D (collinear in 2-D), there is no estimate: estimate() returns
/// false and leaves its output as it was, so a controller fed from it holds its last command.
///
/// Two ways to the same number (both never allocate after construction):
///  - cached: for p <= kMaxCachedAnchors every subset mask's weights W_S (n x p, zero on the
///    missing anchors) and offset c_S are built once at construction (2^p estimators of at
///    most p anchors, each from the estimator's own orthogonal factorisation), and a sample
///    is O(p n): the mask indexes the table.
///  - downdated (p larger, where 2^p tables are out of reach and a mask rarely repeats): the
///    normal equations of the restricted set from cached full-set sums minus the missing
///    anchors' terms. For all pairs, with y_i = a_i - ā (ā the full centroid, cached) and
///    g_i = d_i^2 - |y_i|^2: x = ā - 1/2 S_S^{-1} sum_{i in S} (y_i - ȳ_S) g_i, where
///    S_S = sum_{i in S} y_i y_i^T - |S| ȳ_S ȳ_S^T comes from the cached Y Y^T minus the
///    missing y_i y_i^T: O(p n + q n^2 + n^3) for q missing ranges, the sums over S in one
///    pass over g (zero where missing) against [Y^T 1]. Other pair sets sum
///    their surviving pair rows: O(|I| n^2). A Cholesky pivot below 1e-12 of the trace
///    counts as "does not span".
#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "dcoupling/estimation/distance_coupled_estimator.hpp"

namespace dcoupling {

/// Buffers for one estimate, sized once for n and p.
struct RangeSubsetWorkspace {
  RangeSubsetWorkspace(int dimension, int anchor_count);

  Eigen::MatrixXd gram;  ///< n x n: S_S, then its Cholesky factor
  Eigen::VectorXd sum;   ///< n
  Eigen::VectorXd rhs;   ///< n
  Eigen::VectorXd g;     ///< p: g_i (0 where missing)
  Eigen::VectorXd sums;  ///< n + 1: sum_S y_i g_i, then sum_S g_i
  std::vector<int>
      missing;  ///< p entries: the missing indices come first (a measurement may write them here)
  std::vector<unsigned char> lost;  ///< p flags, all 0 between estimates (pair sets other than all pairs)
};

class RangeSubsetEstimator {
 public:
  /// Subset tables are cached for at most this many anchors (2^8 masks).
  static constexpr int kMaxCachedAnchors = 8;

  explicit RangeSubsetEstimator(const DistanceCoupledEstimator& full);

  int dimension() const { return full_.dimension(); }
  int anchor_count() const { return full_.anchor_count(); }
  const DistanceCoupledEstimator& full() const { return full_; }
  /// True when every subset's weights are tabulated (p <= kMaxCachedAnchors).
  bool cached() const { return !table_valid_.empty(); }

  /// distances: p ranges, NaN where missing. With every range present this is exactly
  /// full().estimate(). Returns false (position_out untouched) when the arrived ranges cannot
  /// fix a position. Never allocates.
  bool estimate(const Eigen::Ref<const Eigen::VectorXd>& distances, RangeSubsetWorkspace& workspace,
                Eigen::Ref<Eigen::VectorXd> position_out) const noexcept;
  /// The same estimate with the missing ranges as the measurement reported them (`missing`:
  /// distinct indices; it may view workspace.missing), so the distances are not scanned for
  /// NaN. The entries at `missing` are not used as ranges: NaN (as measure_* marks them) or
  /// any number (a measurement told not to mark them); every other entry is a range. Finite
  /// entries there let the downdated path sum over every range in contiguous passes and take
  /// the lost terms out. Never allocates.
  bool estimate(const Eigen::Ref<const Eigen::VectorXd>& distances, std::span<const int> missing,
                RangeSubsetWorkspace& workspace, Eigen::Ref<Eigen::VectorXd> position_out) const noexcept;

 private:
  bool estimate_downdated(const Eigen::Ref<const Eigen::VectorXd>& distances, std::span<const int> missing,
                          RangeSubsetWorkspace& ws, Eigen::Ref<Eigen::VectorXd> position_out) const noexcept;

  DistanceCoupledEstimator full_;
  // Cached path: per mask (bit i set = anchor i arrived), W_S^T (p x n) and c_S, stacked.
  std::vector<char> table_valid_;
  Eigen::MatrixXd table_weights_;  ///< p x (n 2^p): block mask is W_S^T
  Eigen::MatrixXd table_offsets_;  ///< n x 2^p
  // Downdated path.
  Eigen::VectorXd centroid_;                ///< ā, n
  Eigen::MatrixXd centred_;                 ///< Y = A - ā 1^T, n x p
  Eigen::MatrixXd centred_and_ones_;        ///< [Y^T 1], p x (n + 1): the sums over S in one pass
  Eigen::VectorXd centred_squared_;         ///< |y_i|^2, p
  Eigen::VectorXd centred_weighted_norms_;  ///< sum_i y_i |y_i|^2, n
  double centred_squared_sum_ = 0.0;        ///< sum_i |y_i|^2
  Eigen::MatrixXd scatter_;                 ///< Y Y^T, n x n
  std::vector<std::pair<int, int>> pairs_;  ///< empty for all pairs
};

}  // namespace dcoupling
