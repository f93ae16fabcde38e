#include "eigen_testing.hpp"

#include <Eigen/LU>
#include <Eigen/QR>

namespace dcoupling::testing {

Eigen::MatrixXd random_rotation(Rng& rng, int n) {
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(random_matrix(rng, n, n));
  Eigen::MatrixXd q = qr.householderQ();
  if (q.determinant() < 0) q.col(0) *= -1.0;
  return q;
}

}  // namespace dcoupling::testing
