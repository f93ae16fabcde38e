#pragma once
// Tolerance helpers that print both sides on failure.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <sstream>

#include "dcoupling/core/random.hpp"

namespace dcoupling::testing {

/// |a - b| <= tol * max(1, |b|) elementwise-norm (absolute near zero, relative beyond).
template <class A, class B>
::testing::AssertionResult eigen_near(const char* a_expr, const char* b_expr, const char* /*tol_expr*/,
                                      const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b,
                                      double tol) {
  if (a.rows() != b.rows() || a.cols() != b.cols())
    return ::testing::AssertionFailure() << a_expr << " is " << a.rows() << "x" << a.cols() << " but "
                                         << b_expr << " is " << b.rows() << "x" << b.cols();
  const double error = (a - b).norm();
  const double scale = std::max(1.0, b.norm());
  if (error <= tol * scale && a.allFinite()) return ::testing::AssertionSuccess();
  Eigen::IOFormat fmt(Eigen::FullPrecision, 0, ", ", "\n", "[", "]");
  return ::testing::AssertionFailure()
         << "|" << a_expr << " - " << b_expr << "| = " << error << " > " << tol << " * " << scale << "\n"
         << a_expr << " =\n"
         << a.format(fmt) << "\n"
         << b_expr << " =\n"
         << b.format(fmt);
}

#define EXPECT_EIGEN_NEAR(a, b, tol) EXPECT_PRED_FORMAT3(::dcoupling::testing::eigen_near, a, b, tol)
#define ASSERT_EIGEN_NEAR(a, b, tol) ASSERT_PRED_FORMAT3(::dcoupling::testing::eigen_near, a, b, tol)

/// n x cols matrix with entries uniform in [-scale, scale).
inline Eigen::MatrixXd random_matrix(Rng& rng, int rows, int cols, double scale = 1.0) {
  Eigen::MatrixXd m(rows, cols);
  for (int j = 0; j < cols; ++j)
    for (int i = 0; i < rows; ++i) m(i, j) = rng.uniform(-scale, scale);
  return m;
}

/// A random proper rotation (det +1) in n-D, from QR of a random matrix.
Eigen::MatrixXd random_rotation(Rng& rng, int n);

/// Exact distances from x to each column of anchors.
inline Eigen::VectorXd exact_distances(const Eigen::MatrixXd& anchors, const Eigen::VectorXd& x) {
  return (anchors.colwise() - x).colwise().norm().transpose();
}

}  // namespace dcoupling::testing
