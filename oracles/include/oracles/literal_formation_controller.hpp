#pragma once
/// Test oracle and benchmark baseline, not installed: the paper's formation law as written,
/// U = C (K (H(X) - B) - X_eq) (eq:formation_control), path (a) of
/// dcoupling/control/formation_controller.hpp.
#include <Eigen/Core>
#include <utility>
#include <vector>

#include "dcoupling/control/formation_controller.hpp"

namespace dcoupling::oracles {

/// (a) The paper's literal group update, kept as the oracle and the benchmark baseline.
/// Allocates; O(|I| m n) per call.
class LiteralFormationController {
 public:
  explicit LiteralFormationController(const DistanceCoupledFormation& formation);

  /// H(X) of eq:formation_distance-coupling, |I| x m. Column k of `distances` (m x m) is
  /// agent k's measurement vector D(x_k, X): entry i is its distance to agent i.
  Eigen::MatrixXd measurement_matrix(const Eigen::MatrixXd& distances) const;
  /// X̃ = K (H - B) (eq:formation_position), n x m.
  Eigen::MatrixXd estimates(const Eigen::MatrixXd& distances) const;
  /// U = C (K (H - B) - X_eq) (eq:formation_control), n x m.
  Eigen::MatrixXd command(const Eigen::MatrixXd& distances) const;

  /// Exact m x m distances D_ik = |x_k - x_i| for positions X (n x m).
  static Eigen::MatrixXd exact_distances(const Eigen::MatrixXd& positions);

 private:
  std::vector<std::pair<int, int>> pairs_;
  Eigen::MatrixXd K_;       ///< n x |I|
  Eigen::VectorXd b_;       ///< |I|
  Eigen::MatrixXd gain_;    ///< C
  Eigen::MatrixXd target_;  ///< X_eq
};

}  // namespace dcoupling::oracles
