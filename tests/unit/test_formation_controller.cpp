// Distance-coupled formation controller (eq:formation_distance-coupling, eq:formation_position,
// eq:formation_control): the literal form (a), the measured per-agent form (b) and the exact
// affine form (c) agree; U vanishes on congruent formations (Corollary 6) and ignores
// translations (Proposition 5).
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <functional>
#include <stdexcept>
#include <string>

#include "dcoupling/control/formation_controller.hpp"
#include "dcoupling/sim/measurement.hpp"
#include "eigen_testing.hpp"
#include "oracles/literal_formation_controller.hpp"

using namespace dcoupling;
using dcoupling::testing::random_matrix;
using dcoupling::testing::random_rotation;

namespace {

std::vector<PairSet> pair_sets_for(int m) {
  std::vector<std::pair<int, int>> cycle;
  for (int i = 0; i + 1 < m; ++i) cycle.emplace_back(i, i + 1);
  cycle.emplace_back(m - 1, 0);
  return {PairSet::all_pairs(), PairSet::reference_to(0), PairSet::from_list(cycle)};
}

Eigen::MatrixXd random_gain(Rng& rng, int n, int trial) {
  if (trial % 2 == 0) return -5.0 * Eigen::MatrixXd::Identity(n, n);
  return random_matrix(rng, n, n, 3.0);
}

// (b) for the group from given distances: column k of D is agent k's measurements.
Eigen::MatrixXd measured_command(const DistanceCoupledFormation& f, const Eigen::MatrixXd& D) {
  Eigen::MatrixXd estimates(f.dimension(), f.agent_count()), U(f.dimension(), f.agent_count());
  for (int k = 0; k < f.agent_count(); ++k) f.estimate_agent(D.col(k), estimates.col(k));
  f.command(estimates, U);
  return U;
}

Eigen::MatrixXd exact_command(const DistanceCoupledFormation& f, const Eigen::MatrixXd& X) {
  FormationWorkspace ws(f.dimension(), f.agent_count());
  Eigen::MatrixXd estimates(f.dimension(), f.agent_count()), U(f.dimension(), f.agent_count());
  f.estimate_exact(X, ws, estimates);
  f.command(estimates, U);
  return U;
}

Eigen::MatrixXd noisy_distances(const Eigen::MatrixXd& X, const NoiseModel& noise, std::uint64_t seed) {
  Eigen::MatrixXd D(X.cols(), X.cols());
  for (Eigen::Index k = 0; k < X.cols(); ++k) {
    Rng rng(seed, {static_cast<std::uint64_t>(k)});
    measure_agent_distances(X, k, noise, rng, D.col(k));
  }
  return D;
}

double command_scale(const DistanceCoupledFormation& f) {
  return std::max(1.0, f.gain().norm() * f.target().norm());
}

}  // namespace

TEST(FormationController, LiteralMeasuredAndExactFormsAgreeWithExactDistances) {
  // n = 2 and 3 take the fixed-size fast path of (c), n = 1 and 4 the general one.
  for (int n : {1, 2, 3, 4}) {
    for (int trial = 0; trial < 12; ++trial) {
      Rng rng(31, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(trial)});
      const int m = std::max(3, n + 1 + trial % 6);  // a cycle needs 3 agents
      const Eigen::MatrixXd Xeq = random_matrix(rng, n, m, 10.0);
      for (const PairSet& pairs : pair_sets_for(m)) {
        const DistanceCoupledFormation f(Xeq, random_gain(rng, n, trial), pairs);
        const oracles::LiteralFormationController literal(f);
        const Eigen::MatrixXd X = random_matrix(rng, n, m, 15.0);
        const Eigen::MatrixXd D = oracles::LiteralFormationController::exact_distances(X);
        const Eigen::MatrixXd Ua = literal.command(D);
        const double tol = 1e-10 * command_scale(f) * std::max(1.0, X.norm());
        EXPECT_LT((measured_command(f, D) - Ua).norm(), tol)
            << "n=" << n << " m=" << m << " " << pairs.describe();
        EXPECT_LT((exact_command(f, X) - Ua).norm(), tol)
            << "n=" << n << " m=" << m << " " << pairs.describe();
      }
    }
  }
}

TEST(FormationController, LiteralAndMeasuredFormsAgreeOnTheSameNoisyDistances) {
  for (int n : {2, 3}) {
    for (int trial = 0; trial < 10; ++trial) {
      Rng rng(32, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(trial)});
      const int m = n + 2 + trial % 4;
      const DistanceCoupledFormation f(random_matrix(rng, n, m, 10.0), random_gain(rng, n, trial));
      const Eigen::MatrixXd X = random_matrix(rng, n, m, 10.0);
      const NoiseModel noise = trial % 2 ? NoiseModel::uniform(2.5) : NoiseModel::gaussian(1.0);
      const Eigen::MatrixXd D = noisy_distances(X, noise, 100 + trial);
      // Agent k's self-distance is exact; k's range to j and j's to k are separate draws.
      EXPECT_EQ(D.diagonal().cwiseAbs().maxCoeff(), 0.0);
      EXPECT_GT((D - D.transpose()).cwiseAbs().maxCoeff(), 1e-3);
      const Eigen::MatrixXd Ua = oracles::LiteralFormationController(f).command(D);
      EXPECT_EIGEN_NEAR(measured_command(f, D), Ua, 1e-10 * command_scale(f))
          << "n=" << n << " trial=" << trial;
      // Noise moved the command off the exact one.
      EXPECT_GT((Ua - exact_command(f, X)).norm(), 1e-3);
    }
  }
}

TEST(FormationController, CommandVanishesOnEveryFormationCongruentToTheTarget) {
  for (int n : {2, 3, 4}) {
    for (int trial = 0; trial < 20; ++trial) {
      Rng rng(33, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(trial)});
      const int m = n + 1 + trial % 5;
      const DistanceCoupledFormation f(random_matrix(rng, n, m, 10.0), random_gain(rng, n, trial));
      const Eigen::MatrixXd X =
          (random_rotation(rng, n) * f.target()).colwise() + Eigen::VectorXd(random_matrix(rng, n, 1, 100.0));
      const double tol = 1e-10 * command_scale(f) * std::max(1.0, X.norm());
      const Eigen::MatrixXd zero = Eigen::MatrixXd::Zero(n, m);
      const Eigen::MatrixXd D = oracles::LiteralFormationController::exact_distances(X);
      EXPECT_LT(oracles::LiteralFormationController(f).command(D).norm(), tol)
          << "n=" << n << " trial=" << trial;
      EXPECT_LT(measured_command(f, D).norm(), tol) << "n=" << n << " trial=" << trial;
      EXPECT_LT(exact_command(f, X).norm(), tol) << "n=" << n << " trial=" << trial;
      // eq:formation_position: every agent believes it is at its own target (Proposition 4).
      FormationWorkspace ws(n, m);
      Eigen::MatrixXd estimates(n, m);
      f.estimate_exact(X, ws, estimates);
      EXPECT_EIGEN_NEAR(estimates, f.target(), 1e-10 * std::max(1.0, X.norm()));
    }
  }
}

TEST(FormationController, CommandIgnoresTranslationsOfTheGroup) {
  for (int n : {2, 3}) {
    for (int trial = 0; trial < 20; ++trial) {
      Rng rng(34, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(trial)});
      const int m = n + 1 + trial % 5;
      const DistanceCoupledFormation f(random_matrix(rng, n, m, 10.0), random_gain(rng, n, trial));
      const Eigen::MatrixXd X = random_matrix(rng, n, m, 10.0);
      const Eigen::VectorXd r = random_matrix(rng, n, 1, 100.0);
      const Eigen::MatrixXd moved = X.colwise() + r;
      const double tol = 1e-10 * command_scale(f) * moved.norm();
      EXPECT_LT((exact_command(f, moved) - exact_command(f, X)).norm(), tol);
      const oracles::LiteralFormationController literal(f);
      EXPECT_LT((literal.command(oracles::LiteralFormationController::exact_distances(moved)) -
                 literal.command(oracles::LiteralFormationController::exact_distances(X)))
                    .norm(),
                tol);
      // With noise too, as long as the draws are the same.
      const NoiseModel noise = NoiseModel::uniform(1.0);
      EXPECT_LT((measured_command(f, noisy_distances(moved, noise, 9)) -
                 measured_command(f, noisy_distances(X, noise, 9)))
                    .norm(),
                tol);
      // A translation is not a free direction of the command in general: U(X) itself is not 0.
      EXPECT_GT(exact_command(f, X).norm(), 1e-6);
    }
  }
}

TEST(FormationController, ExactEstimateIsTheCentredAffineMap) {
  // All pairs: x̃_k = S^{-1} M(X) x_k + c(X), S = sum (a_i - ā)(a_i - ā)^T, M = sum (a_i - ā) x_i^T.
  for (int n : {2, 3, 4}) {
    Rng rng(35, {static_cast<std::uint64_t>(n)});
    const int m = n + 4;
    const DistanceCoupledFormation f(random_matrix(rng, n, m, 10.0), -5.0);
    const Eigen::MatrixXd X = random_matrix(rng, n, m, 10.0);
    const Eigen::MatrixXd A = f.target().colwise() - f.target().rowwise().mean();
    const Eigen::MatrixXd S = A * A.transpose();
    const Eigen::MatrixXd M = A * X.transpose();
    const Eigen::MatrixXd L = S.inverse() * M;
    FormationWorkspace ws(n, m);
    Eigen::MatrixXd estimates(n, m);
    f.estimate_exact(X, ws, estimates);
    EXPECT_EIGEN_NEAR(ws.estimate_linear, L, 1e-12);
    // The affine map applied to each agent's own position.
    const Eigen::MatrixXd Xt = L * X;
    const Eigen::MatrixXd offsets = estimates - Xt;
    for (int k = 1; k < m; ++k) EXPECT_EIGEN_NEAR(offsets.col(k), offsets.col(0), 1e-10);
  }
}

TEST(FormationController, ExactPathKeepsItsPrecisionFarFromTheOrigin) {
  Rng rng(36);
  const DistanceCoupledFormation f(random_matrix(rng, 2, 5, 10.0), -5.0);
  const Eigen::MatrixXd far = f.target().colwise() + Eigen::Vector2d(3e7, -4e7);
  // Congruent, so U = 0; squared norms of 5e7 would lose ~1e-1 in the constant term uncentred.
  EXPECT_LT(exact_command(f, far).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(FormationController, RefusesBadTargetsGainsAndDistanceSizes) {
  auto message = [](const std::function<void()>& make) -> std::string {
    try {
      make();
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "(accepted)";
  };
  const Eigen::MatrixXd collinear = (Eigen::MatrixXd(2, 3) << 0, 1, 2, 0, 1, 2).finished();
  EXPECT_EQ(message([&] { DistanceCoupledFormation(collinear, -5.0); }).rfind("formation: expected", 0), 0u)
      << message([&] { DistanceCoupledFormation(collinear, -5.0); });
  EXPECT_NE(message([&] { DistanceCoupledFormation(collinear, -5.0); }).find("collinear"), std::string::npos);
  const Eigen::MatrixXd square = (Eigen::MatrixXd(2, 4) << 0, 10, 10, 0, 0, 0, 10, 10).finished();
  EXPECT_EQ(
      message([&] { DistanceCoupledFormation(square, Eigen::MatrixXd::Identity(3, 3)); }).rfind("gain:", 0),
      0u);
  const DistanceCoupledFormation f(square, -5.0);
  EXPECT_NE(message([&] {
              oracles::LiteralFormationController(f).command(Eigen::MatrixXd::Zero(3, 4));
            }).find("4x4"),
            std::string::npos);
}
