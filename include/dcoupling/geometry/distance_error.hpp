#pragma once
/// Frame-free comparison of two point sets by their pairwise distances.
#include <Eigen/Core>

namespace dcoupling {

/// Largest | |x_i - x_j| - |x_eq,i - x_eq,j| | over all pairs of columns (positions and
/// target both n x m): zero exactly when the two are congruent (a rotation, reflection and
/// translation apart). O(m² n).
double max_distance_error(const Eigen::MatrixXd& positions, const Eigen::MatrixXd& target);

}  // namespace dcoupling
