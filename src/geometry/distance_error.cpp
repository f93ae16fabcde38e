#include "dcoupling/geometry/distance_error.hpp"

#include <algorithm>
#include <cmath>

namespace dcoupling {

double max_distance_error(const Eigen::MatrixXd& positions, const Eigen::MatrixXd& target) {
  double worst = 0.0;
  for (Eigen::Index i = 0; i < positions.cols(); ++i)
    for (Eigen::Index j = i + 1; j < positions.cols(); ++j)
      worst = std::max(worst, std::abs((positions.col(i) - positions.col(j)).norm() -
                                       (target.col(i) - target.col(j)).norm()));
  return worst;
}

}  // namespace dcoupling
