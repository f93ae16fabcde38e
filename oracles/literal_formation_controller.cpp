#include "oracles/literal_formation_controller.hpp"

#include <stdexcept>
#include <string>

namespace dcoupling::oracles {

LiteralFormationController::LiteralFormationController(const DistanceCoupledFormation& formation)
    : pairs_(formation.estimator().pairs()),
      K_(formation.estimator().matrix_K()),
      b_(formation.estimator().vector_b()),
      gain_(formation.gain()),
      target_(formation.target()) {}

Eigen::MatrixXd LiteralFormationController::measurement_matrix(const Eigen::MatrixXd& distances) const {
  const Eigen::Index m = target_.cols();
  if (distances.rows() != m || distances.cols() != m)
    throw std::invalid_argument("distances: expected an " + std::to_string(m) + "x" + std::to_string(m) +
                                " matrix (column k: agent k's distances), got " +
                                std::to_string(distances.rows()) + "x" + std::to_string(distances.cols()));
  Eigen::MatrixXd H(static_cast<Eigen::Index>(pairs_.size()), m);
  for (Eigen::Index k = 0; k < m; ++k)
    for (std::size_t r = 0; r < pairs_.size(); ++r) {
      const double di = distances(pairs_[r].first, k), dj = distances(pairs_[r].second, k);
      H(static_cast<Eigen::Index>(r), k) = di * di - dj * dj;
    }
  return H;
}

Eigen::MatrixXd LiteralFormationController::estimates(const Eigen::MatrixXd& distances) const {
  const Eigen::MatrixXd H = measurement_matrix(distances);
  const Eigen::MatrixXd B = b_ * Eigen::RowVectorXd::Ones(H.cols());
  return K_ * (H - B);
}

Eigen::MatrixXd LiteralFormationController::command(const Eigen::MatrixXd& distances) const {
  return gain_ * (estimates(distances) - target_);
}

Eigen::MatrixXd LiteralFormationController::exact_distances(const Eigen::MatrixXd& positions) {
  const Eigen::Index m = positions.cols();
  Eigen::MatrixXd D(m, m);
  for (Eigen::Index k = 0; k < m; ++k)
    for (Eigen::Index i = 0; i < m; ++i) D(i, k) = (positions.col(k) - positions.col(i)).norm();
  return D;
}

}  // namespace dcoupling::oracles
