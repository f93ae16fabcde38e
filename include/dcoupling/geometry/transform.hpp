#pragma once
/// Affine maps world <- anchor frame: a = T ã + r (§ stability under transformations).
#include <Eigen/Core>

namespace dcoupling {

/// 2-D rotation by `degrees` (counter-clockwise).
Eigen::Matrix2d rotation_2d(double degrees);
/// 3-D rotation by `degrees` about `axis` (any non-zero length; Rodrigues' formula).
Eigen::Matrix3d rotation_3d(const Eigen::Vector3d& axis, double degrees);

struct AffineTransform {
  Eigen::MatrixXd linear;       ///< T, n x n, invertible
  Eigen::VectorXd translation;  ///< r, n

  static AffineTransform identity(int n) {
    return {Eigen::MatrixXd::Identity(n, n), Eigen::VectorXd::Zero(n)};
  }
  int dimension() const { return static_cast<int>(linear.rows()); }
  /// Columns of `points` (n x p) mapped to T p + r.
  Eigen::MatrixXd apply(const Eigen::MatrixXd& points) const {
    return (linear * points).colwise() + translation;
  }
  /// Throws std::invalid_argument unless T is square, invertible and finite and r matches.
  void validate() const;
};

}  // namespace dcoupling
