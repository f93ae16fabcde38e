#pragma once
// The distance-coupled estimator over a subset of the anchors (eq:distance-coupled_position),
// which the range and the TDoA localizers build once per anchor mask and cache: private to
// src/localization.
#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <string>

namespace dcoupling::detail {

/// "[0, 2, 5]": the anchors in `mask`, for messages.
std::string mask_to_list(std::uint64_t mask);

struct SubsetEstimator {
  Eigen::MatrixXd weights;        // W, solve dimension x members
  Eigen::VectorXd offset;         // c
  std::string degenerate_reason;  // non-empty: cannot locate from this subset
};

/// The estimator x = W d² + c over the anchors `members` (increasing indices into the columns
/// of solve_anchors; `mask` their bits), or why it cannot be: the anchors are flatter than
/// min_flatness (AnchorGeometry) or the estimator refuses them.
SubsetEstimator subset_estimator(const Eigen::MatrixXd& solve_anchors, std::span<const int> members,
                                 std::uint64_t mask, double min_flatness);

}  // namespace dcoupling::detail
