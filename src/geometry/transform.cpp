#include "dcoupling/geometry/transform.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "dcoupling/core/invalid_input.hpp"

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
    throw InvalidInput("rotation axis", "a finite non-zero vector", "length " + std::to_string(length));
  return Eigen::AngleAxisd(degrees * std::numbers::pi / 180.0, axis / length).toRotationMatrix();
}

void AffineTransform::validate() const {
  const auto n = linear.rows();
  if (linear.cols() != n)
    throw InvalidInput("transform matrix", "a square matrix",
                       std::to_string(n) + "x" + std::to_string(linear.cols()));
  if (translation.size() != n)
    throw InvalidInput("translation", std::to_string(n) + " coordinates", std::to_string(translation.size()));
  if (!linear.allFinite() || !translation.allFinite()) throw InvalidInput("transform", "finite numbers");
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(linear);
  if (!lu.isInvertible())
    throw InvalidInput("transform matrix", "an invertible matrix",
                       "rank " + std::to_string(lu.rank()) + " of " + std::to_string(n));
}

}  // namespace dcoupling
