// The formation loop linearised at X_eq: n(n+1)/2 zero eigenvalues from rigid motions; for
// the distance-coupled law with C = alpha I the rest are 2 alpha and alpha, for any X_eq.
#include <gtest/gtest.h>

#include <algorithm>
#include <complex>

#include "dcoupling/analysis/formation_linearization.hpp"
#include "dcoupling/sim/formation_simulation.hpp"
#include "eigen_testing.hpp"

using namespace dcoupling;
using dcoupling::testing::random_matrix;

namespace {

int count_near(const std::vector<std::complex<double>>& eigenvalues, double value, double tol) {
  return static_cast<int>(std::count_if(eigenvalues.begin(), eigenvalues.end(),
                                        [&](const auto& z) { return std::abs(z - value) < tol; }));
}

}  // namespace

TEST(FormationLinearization, DistanceCoupledScalarGainHasAlphaAndTwoAlphaModes) {
  for (int n : {2, 3}) {
    for (int m = n + 1; m <= n + 5; ++m) {
      Rng rng(61, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(m)});
      const double alpha = -rng.uniform(0.5, 8.0);
      const FormationProblem problem{DistanceCoupledFormation(random_matrix(rng, n, m, 10.0), alpha), {}};
      const FormationLinearization lin = linearize_formation(problem.controller);
      const int rigid = n * (n + 1) / 2;
      ASSERT_EQ(static_cast<int>(lin.eigenvalues.size()), n * m);
      EXPECT_EQ(lin.rigid_modes, rigid);
      EXPECT_EQ(count_near(lin.eigenvalues, 0.0, 1e-7), rigid) << "n=" << n << " m=" << m;
      EXPECT_EQ(count_near(lin.eigenvalues, 2 * alpha, 1e-7), rigid) << "n=" << n << " m=" << m;
      EXPECT_EQ(count_near(lin.eigenvalues, alpha, 1e-7), n * (m - n - 1)) << "n=" << n << " m=" << m;
      EXPECT_TRUE(lin.locally_stable);
      EXPECT_NEAR(lin.largest_transverse_real_part, m > n + 1 ? alpha : 2 * alpha,
                  1e-7);  // a simplex has no alpha modes
      // Rigid motions are in the kernel: a translation and (2-D) a rotation generator.
      const Eigen::VectorXd translation = Eigen::VectorXd::Ones(n).replicate(m, 1);
      EXPECT_LT((lin.jacobian * translation).norm(), 1e-8);
    }
  }
}

TEST(FormationLinearization, PositiveGainIsFlaggedUnstable) {
  const Eigen::MatrixXd square = (Eigen::MatrixXd(2, 4) << 0, 10, 10, 0, 0, 0, 10, 10).finished();
  const FormationLinearization lin = linearize_formation(DistanceCoupledFormation(square, 5.0));
  EXPECT_FALSE(lin.locally_stable);
  EXPECT_NEAR(lin.largest_transverse_real_part, 10.0, 1e-7);
  EXPECT_NEAR(lin.eigenvalues.front().real(), 10.0, 1e-7);
}

TEST(FormationLinearization, GradientJacobianMatchesFiniteDifferencesAndSeesFlexibleGraphs) {
  Rng rng(62);
  const Eigen::MatrixXd target = random_matrix(rng, 2, 5, 5.0);
  const GradientFormation law(target, 0.3);
  const FormationLinearization lin = linearize_formation(law);
  Eigen::MatrixXd numeric(10, 10), plus(2, 5), minus(2, 5);
  for (int c = 0; c < 10; ++c) {
    Eigen::MatrixXd X = target;
    X(c % 2, c / 2) += 1e-5;
    law.command(X, plus);
    X(c % 2, c / 2) -= 2e-5;
    law.command(X, minus);
    numeric.col(c) = Eigen::Map<Eigen::VectorXd>(Eigen::MatrixXd((plus - minus) / 2e-5).data(), 10);
  }
  EXPECT_EIGEN_NEAR(lin.jacobian, numeric, 1e-6);
  EXPECT_TRUE(lin.locally_stable);  // the complete graph is rigid

  const Eigen::MatrixXd square = (Eigen::MatrixXd(2, 4) << 0, 10, 10, 0, 0, 0, 10, 10).finished();
  const FormationLinearization ring =
      linearize_formation(GradientFormation(square, 0.01, {{0, 1}, {1, 2}, {2, 3}, {3, 0}}));
  EXPECT_FALSE(ring.locally_stable);
  EXPECT_TRUE(ring.marginal);  // the square can shear at no cost
}
