#include "oracles/matrix_form_estimator.hpp"

#include "dcoupling/core/argument_checks.hpp"

namespace dcoupling::oracles {

MatrixFormEstimator::MatrixFormEstimator(const DistanceCoupledEstimator& estimator)
    : pairs_(estimator.pairs()), K_(estimator.matrix_K()), b_(estimator.vector_b()) {}

void MatrixFormEstimator::estimate(const Eigen::Ref<const Eigen::VectorXd>& distances,
                                   Eigen::Ref<Eigen::VectorXd> workspace_h,
                                   Eigen::Ref<Eigen::VectorXd> position_out) const noexcept {
  DCOUPLING_CHECK_ARGUMENT_SIZE(workspace_h.size(), b_.size());
  DCOUPLING_CHECK_ARGUMENT_SIZE(position_out.size(), K_.rows());
  for (std::size_t r = 0; r < pairs_.size(); ++r) {
    const double di = distances[pairs_[r].first], dj = distances[pairs_[r].second];
    workspace_h[static_cast<Eigen::Index>(r)] = di * di - dj * dj - b_[static_cast<Eigen::Index>(r)];
  }
  position_out.noalias() = K_ * workspace_h;
}

Eigen::VectorXd MatrixFormEstimator::estimate(const Eigen::VectorXd& distances) const {
  Eigen::VectorXd h(b_.size()), x(K_.rows());
  estimate(distances, h, x);
  return x;
}

}  // namespace dcoupling::oracles
