#include "dcoupling/geometry/transform.hpp"
#include "dcoupling/core/shape_text.hpp"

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
    throw InvalidInput("rotation axis", "a finite non-zero vector", "length " + value_text(length));
  return Eigen::AngleAxisd(degrees * std::numbers::pi / 180.0, axis / length).toRotationMatrix();
}

void AffineTransform::validate() const {
  const auto n = linear.rows();
  if (linear.cols() != n)
    throw InvalidInput("transform matrix", "a square matrix",
                       value_text(n) + "x" + value_text(linear.cols()));
  if (translation.size() != n)
    throw InvalidInput("translation", value_text(n) + " coordinates", value_text(translation.size()));
  if (!linear.allFinite() || !translation.allFinite()) throw InvalidInput("transform", "finite numbers");
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(linear);
  if (!lu.isInvertible())
    throw InvalidInput("transform matrix", "an invertible matrix",
                       "rank " + value_text(lu.rank()) + " of " + value_text(n));
}

}  // namespace dcoupling
