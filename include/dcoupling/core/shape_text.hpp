#pragma once
/// "rows x cols" of a matrix, for the `expected ..., got ...` messages of size checks.
#include <Eigen/Core>
#include <string>

namespace dcoupling {

inline std::string shape_text(const Eigen::MatrixXd& m) {
  return std::to_string(m.rows()) + "x" + std::to_string(m.cols());
}

}  // namespace dcoupling
