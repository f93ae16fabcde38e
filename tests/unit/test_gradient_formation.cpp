// Gradient distance formation control (the baseline): the command is minus the gradient of
// V = k/4 sum (|x_i - x_j|^2 - d*_ij^2)^2, vanishes on congruent formations, commutes with
// rigid motions; bad gains and edge lists are refused.
#include <gtest/gtest.h>

#include <functional>
#include <stdexcept>
#include <string>

#include "dcoupling/control/gradient_formation.hpp"
#include "eigen_testing.hpp"

using namespace dcoupling;
using dcoupling::testing::random_matrix;
using dcoupling::testing::random_rotation;

namespace {

double potential(const GradientFormation& g, const Eigen::MatrixXd& X) {
  double v = 0.0;
  for (const auto& [i, j] : g.edges()) {
    const double e =
        (X.col(i) - X.col(j)).squaredNorm() - (g.target().col(i) - g.target().col(j)).squaredNorm();
    v += e * e;
  }
  return g.gain() / 4.0 * v;
}

Eigen::MatrixXd command(const GradientFormation& g, const Eigen::MatrixXd& X) {
  Eigen::MatrixXd U(X.rows(), X.cols());
  g.command(X, U);
  return U;
}

std::vector<std::pair<int, int>> cycle(int m) {
  std::vector<std::pair<int, int>> e;
  for (int i = 0; i < m; ++i) e.emplace_back(i, (i + 1) % m);
  return e;
}

std::string message(const std::function<void()>& make) {
  try {
    make();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(accepted)";
}

}  // namespace

TEST(GradientFormation, CommandIsMinusTheGradientOfThePotential) {
  for (int n : {2, 3}) {
    for (int trial = 0; trial < 6; ++trial) {
      Rng rng(41, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(trial)});
      const int m = 4 + trial;
      const GradientFormation g(random_matrix(rng, n, m, 3.0), 0.7,
                                trial % 2 ? cycle(m) : std::vector<std::pair<int, int>>{});
      const Eigen::MatrixXd X = random_matrix(rng, n, m, 3.0);
      const Eigen::MatrixXd U = command(g, X);
      // V is a quartic: central differences are exact up to h^2 V'''/6 and rounding.
      const double h = 1e-4;
      for (int k = 0; k < m; ++k)
        for (int i = 0; i < n; ++i) {
          Eigen::MatrixXd plus = X, minus = X;
          plus(i, k) += h;
          minus(i, k) -= h;
          const double gradient = (potential(g, plus) - potential(g, minus)) / (2 * h);
          EXPECT_NEAR(U(i, k), -gradient, 1e-5 * std::max(1.0, std::abs(gradient)))
              << "n=" << n << " k=" << k;
        }
    }
  }
}

TEST(GradientFormation, AgentCommandWithExactRangesMatchesTheGroupCommand) {
  Rng rng(42);
  const GradientFormation g(random_matrix(rng, 3, 6, 5.0), 0.2, cycle(6));
  const Eigen::MatrixXd X = random_matrix(rng, 3, 6, 5.0);
  const Eigen::MatrixXd U = command(g, X);
  Eigen::VectorXd u(3);
  for (int k = 0; k < 6; ++k) {
    const Eigen::VectorXd d = (X.colwise() - X.col(k)).colwise().norm().transpose();
    g.agent_command(X, k, d, u);
    EXPECT_EIGEN_NEAR(u, U.col(k), 1e-12);
  }
}

TEST(GradientFormation, VanishesOnCongruentFormationsAndCommutesWithRigidMotions) {
  for (int n : {2, 3}) {
    Rng rng(43, {static_cast<std::uint64_t>(n)});
    const GradientFormation g(random_matrix(rng, n, 5, 10.0), 0.01);
    const Eigen::MatrixXd R = random_rotation(rng, n);
    const Eigen::VectorXd r = random_matrix(rng, n, 1, 50.0);
    EXPECT_LT(command(g, (R * g.target()).colwise() + r).norm(), 1e-9);
    const Eigen::MatrixXd X = random_matrix(rng, n, 5, 10.0);
    const Eigen::MatrixXd U = command(g, X);
    EXPECT_EIGEN_NEAR(command(g, (R * X).colwise() + r), R * U, 1e-10);
    // Internal forces: the centroid does not move.
    EXPECT_LT(U.rowwise().sum().norm(), 1e-9 * U.norm());
  }
}

TEST(GradientFormation, RigidityOfTheGraphAtTheTarget) {
  const Eigen::MatrixXd square = (Eigen::MatrixXd(2, 4) << 0, 10, 10, 0, 0, 0, 10, 10).finished();
  const GradientFormation complete(square, 1.0);
  EXPECT_TRUE(complete.is_complete_graph());
  EXPECT_EQ(complete.rigid_rank(), 5);
  EXPECT_EQ(complete.rigidity_rank(), 5);
  const GradientFormation ring(square, 1.0, cycle(4));  // a square of bars can shear
  EXPECT_EQ(ring.rigidity_rank(), 4);
  auto braced = cycle(4);
  braced.emplace_back(0, 2);
  EXPECT_EQ(GradientFormation(square, 1.0, braced).rigidity_rank(), 5);
}

TEST(GradientFormation, RefusesNonPositiveGainsAndBadEdges) {
  const Eigen::MatrixXd square = (Eigen::MatrixXd(2, 4) << 0, 10, 10, 0, 0, 0, 10, 10).finished();
  const std::string negative = message([&] { GradientFormation(square, -5.0); });
  EXPECT_EQ(negative.rfind("gain: expected k > 0", 0), 0u) << negative;
  EXPECT_NE(negative.find("got -5"), std::string::npos) << negative;
  EXPECT_EQ(message([&] { GradientFormation(square, 0.0); }).rfind("gain:", 0), 0u);
  EXPECT_EQ(message([&] {
              GradientFormation(square, 1.0, {{0, 4}});
            }),
            "edges[0]: expected agent indices in [0, 3], got [0, 4]");
  EXPECT_EQ(message([&] {
              GradientFormation(square, 1.0, {{0, 1}, {2, 2}});
            }),
            "edges[1]: expected two different agents, got [2, 2]");
  EXPECT_EQ(message([&] {
              GradientFormation(square, 1.0, {{0, 1}, {1, 0}});
            }),
            "edges[1]: expected each edge once, got [1, 0] again");
  EXPECT_EQ(message([&] { GradientFormation(Eigen::MatrixXd::Zero(2, 1), 1.0); }).rfind("formation:", 0), 0u);
}
