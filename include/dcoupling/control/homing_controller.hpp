#pragma once
/// Distance-coupled homing controller u = C (K (h - b) - x_eq) (eq:distance-coupled_control).
#include <Eigen/Core>

#include "dcoupling/core/argument_checks.hpp"
#include "dcoupling/estimation/distance_coupled_estimator.hpp"

namespace dcoupling {

struct HomingController {
  Eigen::MatrixXd gain;  ///< C, n x n (the paper: C = alpha I, alpha = -5)

  static HomingController scalar(double alpha, int n) { return {alpha * Eigen::MatrixXd::Identity(n, n)}; }
  /// Throws std::invalid_argument unless C is n x n and finite.
  void validate(int n) const;

  /// u = C (estimate - target); all vectors of size n. Never allocates.
  template <class Estimate, class Target, class Command>
  void command(const Eigen::MatrixBase<Estimate>& estimate, const Eigen::MatrixBase<Target>& target,
               const Eigen::MatrixBase<Command>& command_out) const noexcept {
    DCOUPLING_CHECK_ARGUMENT_SIZE(estimate.size(), gain.cols());
    DCOUPLING_CHECK_ARGUMENT_SIZE(target.size(), gain.cols());
    DCOUPLING_CHECK_ARGUMENT_SIZE(command_out.size(), gain.rows());
    // Two products of plain vectors: a product with the expression (estimate - target)
    // would evaluate it into a heap temporary.
    auto& u = const_cast<Eigen::MatrixBase<Command>&>(command_out);
    u.noalias() = gain * estimate;
    u.noalias() -= gain * target;
  }
};

}  // namespace dcoupling
