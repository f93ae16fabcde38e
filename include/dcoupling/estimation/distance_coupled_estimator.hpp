#pragma once
/// Distance-coupled position estimate (eq:policy_components, eq:distance-coupled_position).
///
/// The estimate x = K (h - b) is linear in the squared distances for every pair set:
/// with P the |I| x p signed incidence matrix of the pairs, h - b = P g where
/// g_i = d_i^2 - |a_i|^2, so x = K P g. Writing L = P^T P (the pair graph's Laplacian),
/// A^T A = 4 Ã L Ã^T and K P = -1/2 (Ã L Ã^T)^{-1} Ã L. For all pairs L = p I - 1 1^T and
/// this is the centred closed form x = -1/2 S^{-1} sum_i (a_i - ā) g_i (docs/theory.md §2).
/// The model stores W = K P (n x p) and c = -W |a|^2, so one estimate is O(p n).
#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "dcoupling/core/argument_checks.hpp"
#include "dcoupling/estimation/pair_set.hpp"

namespace dcoupling {

/// Above this cond(AᵀA) the anchors are accepted but `run` and `check` warn: the estimate
/// amplifies range errors by about sqrt(cond(AᵀA)) (the weights themselves stay accurate to
/// eps sqrt(cond(AᵀA)), from an orthogonal factorisation of the centred anchors).
inline constexpr double kIllConditionedAnchors = 1e8;

struct EstimatorOptions {
  /// Anchors are refused when cond(A^T A) exceeds this (numerically rank-deficient).
  double max_condition_number = 1e12;
  /// Two anchors closer than this, relative to the anchor set's extent, are "repeated".
  double repeated_anchor_tolerance = 1e-9;
  /// How errors name the anchor set (InvalidInput::field) and its members in their text: the
  /// formation law's anchors are the agents of its target formation ("formation", "agents").
  std::string field = "anchors";
  std::string members = "anchors";
};

class DistanceCoupledEstimator {
 public:
  /// anchors: n x p, one anchor per column (n >= 1, p >= n + 1).
  /// Throws InvalidInput (field options.field or "pairs") for degenerate input.
  explicit DistanceCoupledEstimator(Eigen::MatrixXd anchors, PairSet pair_set = PairSet::all_pairs(),
                                    const EstimatorOptions& options = {});

  int dimension() const { return static_cast<int>(anchors_.rows()); }
  int anchor_count() const { return static_cast<int>(anchors_.cols()); }
  const Eigen::MatrixXd& anchors() const { return anchors_; }
  const PairSet& pair_set() const { return pair_set_; }
  /// |I|: p(p-1)/2 for all pairs, p-1 for a reference anchor, the list's length otherwise.
  std::size_t pair_count() const;
  /// The expanded pair list (i, j): row r of A is -2 (a_i - a_j)^T. Built on request: the
  /// all-pairs set is not stored (it would make set-up memory O(p^2); the model is O(p n)).
  std::vector<std::pair<int, int>> pairs() const;

  /// cond(A^T A) in the 2-norm: (sigma_max / sigma_min)^2 of A's singular values.
  double gram_condition_number() const { return condition_number_; }
  /// gram_condition_number() > kIllConditionedAnchors.
  bool ill_conditioned() const { return condition_number_ > kIllConditionedAnchors; }

  /// W = K P, n x p: the estimate's weights on the squared distances.
  const Eigen::MatrixXd& squared_distance_weights() const { return weights_; }
  /// c = -K b: the estimate's constant term.
  const Eigen::VectorXd& offset() const { return offset_; }

  /// x = K (h - b) from measured distances d (length p). O(p n), never allocates.
  template <class Distances, class Position>
  void estimate(const Eigen::MatrixBase<Distances>& distances,
                const Eigen::MatrixBase<Position>& position_out) const noexcept {
    DCOUPLING_CHECK_ARGUMENT_SIZE(distances.size(), anchor_count());
    DCOUPLING_CHECK_ARGUMENT_SIZE(position_out.size(), dimension());
    auto& x = const_cast<Eigen::MatrixBase<Position>&>(position_out);
    // One contiguous dot product per coordinate (W^T is stored column-major).
    const auto squared = distances.derived().array().square().matrix();
    for (Eigen::Index j = 0; j < weights_transposed_.cols(); ++j)
      x[j] = offset_[j] + weights_transposed_.col(j).dot(squared);
  }

  Eigen::VectorXd estimate(const Eigen::VectorXd& distances) const;

  /// The matrices of eq:policy_components, built on request (|I| rows: O(p^2) for all pairs).
  Eigen::MatrixXd matrix_A() const;
  Eigen::VectorXd vector_b() const;
  /// K = (A^T A)^{-1} A^T, n x |I|.
  Eigen::MatrixXd matrix_K() const;

 private:
  Eigen::MatrixXd anchors_;
  /// Calls f(r, i, j) for every pair r = (i, j) of I, in row order.
  template <class F>
  void for_each_pair(F&& f) const;

  PairSet pair_set_;
  std::vector<std::pair<int, int>> pairs_;  ///< validated pairs; empty for Kind::all (generated on demand)
  Eigen::MatrixXd weights_;
  Eigen::MatrixXd weights_transposed_;  ///< W^T, p x n, for the hot path
  Eigen::VectorXd offset_;
  double condition_number_ = 0.0;
};

}  // namespace dcoupling
