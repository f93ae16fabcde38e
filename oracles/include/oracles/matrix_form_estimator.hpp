#pragma once
/// Test oracle and benchmark baseline, not installed: the paper's literal estimate
/// x = K (h - b) (eq:distance-coupled_position), against which the library's closed form
/// (DistanceCoupledEstimator) is checked.
#include <Eigen/Core>
#include <utility>
#include <vector>

#include "dcoupling/estimation/distance_coupled_estimator.hpp"

namespace dcoupling::oracles {

/// The paper's literal form x = K (h - b) with K, b stored: O(|I| n) per estimate.
/// Kept as the oracle for the closed form and as the benchmark's baseline.
class MatrixFormEstimator {
 public:
  explicit MatrixFormEstimator(const DistanceCoupledEstimator& estimator);

  /// workspace_h must have |I| entries; never allocates.
  void estimate(const Eigen::Ref<const Eigen::VectorXd>& distances, Eigen::Ref<Eigen::VectorXd> workspace_h,
                Eigen::Ref<Eigen::VectorXd> position_out) const noexcept;
  Eigen::VectorXd estimate(const Eigen::VectorXd& distances) const;
  Eigen::Index pair_count() const { return b_.size(); }

 private:
  std::vector<std::pair<int, int>> pairs_;
  Eigen::MatrixXd K_;
  Eigen::VectorXd b_;
};

}  // namespace dcoupling::oracles
