#include "dcoupling/geometry/transform.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace dcoupling {

Eigen::Matrix2d rotation_2d(double degrees) {
  const double theta = degrees * std::numbers::pi / 180.0;
  Eigen::Matrix2d R;
  R << std::cos(theta), -std::sin(theta), std::sin(theta), std::cos(theta);
  return R;
}

Eigen::Matrix3d rotation_3d(const Eigen::Vector3d& axis, double degrees) {
  const double length = axis.norm();
  if (!(length > 0.0) || !std::isfinite(length))
    throw std::invalid_argument("rotation axis: expected a finite non-zero vector, got length " +
                                std::to_string(length));
  return Eigen::AngleAxisd(degrees * std::numbers::pi / 180.0, axis / length).toRotationMatrix();
}

void AffineTransform::validate() const {
  const auto n = linear.rows();
  if (linear.cols() != n)
    throw std::invalid_argument("transform matrix: expected a square matrix, got " + std::to_string(n) + "x" +
                                std::to_string(linear.cols()));
  if (translation.size() != n)
    throw std::invalid_argument("translation: expected " + std::to_string(n) + " coordinates, got " +
                                std::to_string(translation.size()));
  if (!linear.allFinite() || !translation.allFinite())
    throw std::invalid_argument("transform: expected finite numbers");
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(linear);
  if (!lu.isInvertible())
    throw std::invalid_argument("transform matrix: expected an invertible matrix, got rank " +
                                std::to_string(lu.rank()) + " of " + std::to_string(n));
}

}  // namespace dcoupling
