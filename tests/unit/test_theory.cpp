// The identities of docs/theory.md that no other test checks, each against an oracle written
// here from the paper's matrices (eq:policy_components): the collapsed closed forms of the
// estimator (§2), the affine estimate and closed loop under anchor error (§3), and the
// spectrum of the formation loop linearised at X_eq (§4.3). Seeded random instances.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <numbers>

#include "dcoupling/analysis/formation_linearization.hpp"
#include "dcoupling/analysis/homing_prediction.hpp"
#include "dcoupling/estimation/distance_coupled_estimator.hpp"
#include "dcoupling/sim/formation_simulation.hpp"
#include "eigen_testing.hpp"

using namespace dcoupling;
using dcoupling::testing::exact_distances;
using dcoupling::testing::random_matrix;

namespace {

// Estimators on random anchors can be refused when the draw is nearly degenerate; these
// sizes and scales never are for the seeds below.
Eigen::MatrixXd random_anchors(Rng& rng, int n, int p) { return random_matrix(rng, n, p, 10.0); }

// g_i = d_i^2 - |a_i|^2.
Eigen::VectorXd shifted_squares(const Eigen::MatrixXd& anchors, const Eigen::VectorXd& d) {
  return d.array().square().matrix() - anchors.colwise().squaredNorm().transpose();
}

Eigen::VectorXd noisy(Rng& rng, Eigen::VectorXd d) {
  for (Eigen::Index i = 0; i < d.size(); ++i) d[i] += rng.uniform(-0.5, 0.5);
  return d;
}

// The pair graph's signed incidence matrix P (|I| x p): row r is e_i - e_j for pair (i, j).
Eigen::MatrixXd incidence(const std::vector<std::pair<int, int>>& pairs, int p) {
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(pairs.size()), p);
  for (std::size_t r = 0; r < pairs.size(); ++r) {
    P(static_cast<Eigen::Index>(r), pairs[r].first) = 1.0;
    P(static_cast<Eigen::Index>(r), pairs[r].second) = -1.0;
  }
  return P;
}

}  // namespace

// §2.2: A^T A = 4 p S, A^T (h - b) = -2 p sum_i (a_i - ā) g_i, so x = -1/2 S^-1 sum_i (a_i - ā) g_i.
TEST(Theory, AllPairsSumsCollapseToTheCentredForm) {
  for (int n : {1, 2, 3, 4}) {
    for (int trial = 0; trial < 10; ++trial) {
      Rng rng(1301, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(trial)});
      const int p = n + 1 + trial;
      const Eigen::MatrixXd anchors = random_anchors(rng, n, p);
      const DistanceCoupledEstimator estimator(anchors);
      const Eigen::MatrixXd A = estimator.matrix_A();
      const Eigen::VectorXd b = estimator.vector_b();
      const Eigen::MatrixXd centred = anchors.colwise() - anchors.rowwise().mean();
      const Eigen::MatrixXd S = centred * centred.transpose();
      EXPECT_EIGEN_NEAR(Eigen::MatrixXd(A.transpose() * A), Eigen::MatrixXd(4.0 * p * S), 1e-12) << "n=" << n;

      // h from noisy distances (the identities hold off the exact manifold too).
      const Eigen::VectorXd d = noisy(rng, exact_distances(anchors, random_matrix(rng, n, 1, 15.0)));
      Eigen::VectorXd h(b.size());
      const auto pairs = estimator.pairs();
      for (std::size_t r = 0; r < pairs.size(); ++r)
        h[static_cast<Eigen::Index>(r)] =
            d[pairs[r].first] * d[pairs[r].first] - d[pairs[r].second] * d[pairs[r].second];
      const Eigen::VectorXd g = shifted_squares(anchors, d);
      EXPECT_EIGEN_NEAR(Eigen::VectorXd(A.transpose() * (h - b)), Eigen::VectorXd(-2.0 * p * centred * g),
                        1e-12);
      const Eigen::VectorXd centred_form = -0.5 * S.ldlt().solve(centred * g);
      EXPECT_EIGEN_NEAR(estimator.estimate(d), centred_form, 1e-10) << "n=" << n << " p=" << p;
      EXPECT_EIGEN_NEAR(estimator.squared_distance_weights(), Eigen::MatrixXd(-0.5 * S.ldlt().solve(centred)),
                        1e-10);
    }
  }
}

// §2.3: a reference anchor r gives the same form centred on a_r instead of ā:
// x = -1/2 S_r^-1 sum_j (a_j - a_r)(g_j - g_r), S_r = sum_j (a_j - a_r)(a_j - a_r)^T.
TEST(Theory, ReferencePairsAreTheFormCentredOnTheReference) {
  for (int n : {2, 3}) {
    for (int trial = 0; trial < 10; ++trial) {
      Rng rng(1302, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(trial)});
      const int p = n + 1 + trial % 5;
      const int ref = trial % p;
      const Eigen::MatrixXd anchors = random_anchors(rng, n, p);
      const DistanceCoupledEstimator estimator(anchors, PairSet::reference_to(ref));
      const Eigen::VectorXd d = noisy(rng, exact_distances(anchors, random_matrix(rng, n, 1, 15.0)));
      const Eigen::VectorXd g = shifted_squares(anchors, d);
      const Eigen::MatrixXd offsets = anchors.colwise() - anchors.col(ref);
      const Eigen::MatrixXd S_r = offsets * offsets.transpose();
      const Eigen::VectorXd gap = g.array() - g[ref];
      const Eigen::VectorXd expected = -0.5 * S_r.ldlt().solve(offsets * gap);
      EXPECT_EIGEN_NEAR(estimator.estimate(d), expected, 1e-10) << "n=" << n << " p=" << p << " ref=" << ref;
      // It is a different estimator from all pairs once the distances are noisy.
      if (p > n + 1) {
        EXPECT_GT((DistanceCoupledEstimator(anchors).estimate(d) - expected).norm(), 1e-6);
      }
    }
  }
}

// §2.4: any pair set, L = P^T P: A^T A = 4 Ã L Ã^T and W = K P = -1/2 (Ã L Ã^T)^-1 Ã L, with
// W 1 = 0 and -2 W Ã^T = I (what makes the estimate exact: §2.1).
TEST(Theory, AnyPairSetIsTheLaplacianForm) {
  for (int n : {2, 3}) {
    for (int trial = 0; trial < 10; ++trial) {
      Rng rng(1303, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(trial)});
      const int p = n + 2 + trial % 4;
      const Eigen::MatrixXd anchors = random_anchors(rng, n, p);
      // A connected list: a path plus one chord, in scrambled orientation.
      std::vector<std::pair<int, int>> list;
      for (int i = 0; i + 1 < p; ++i) list.emplace_back(trial % 2 ? i + 1 : i, trial % 2 ? i : i + 1);
      list.emplace_back(0, p - 1);
      const DistanceCoupledEstimator estimator(anchors, PairSet::from_list(list));
      const Eigen::MatrixXd P = incidence(estimator.pairs(), p);
      const Eigen::MatrixXd L = P.transpose() * P;
      const Eigen::MatrixXd A = estimator.matrix_A();
      const Eigen::MatrixXd gram = anchors * L * anchors.transpose();
      EXPECT_EIGEN_NEAR(Eigen::MatrixXd(A.transpose() * A), Eigen::MatrixXd(4.0 * gram), 1e-12);
      const Eigen::MatrixXd W = estimator.squared_distance_weights();
      EXPECT_EIGEN_NEAR(W, Eigen::MatrixXd(-0.5 * gram.ldlt().solve(anchors * L)), 1e-10);
      EXPECT_EIGEN_NEAR(W, Eigen::MatrixXd(estimator.matrix_K() * P), 1e-10);
      EXPECT_LT((W * Eigen::VectorXd::Ones(p)).norm(), 1e-12);
      EXPECT_EIGEN_NEAR(Eigen::MatrixXd(-2.0 * W * anchors.transpose()), Eigen::MatrixXd::Identity(n, n),
                        1e-10);
      EXPECT_EIGEN_NEAR(estimator.offset(), Eigen::VectorXd(-W * anchors.colwise().squaredNorm().transpose()),
                        1e-12);
    }
  }
}

// §3.1: true anchors a_i = T ã_i + r, exact distances: x̃ = T^T (x - r) + c_T, with c_T the
// matrix form K vstack(|T ã_i|^2 - |ã_i|^2 - |T ã_j|^2 + |ã_j|^2) and 0 for orthogonal T.
TEST(Theory, AnchorErrorMakesTheEstimateAffine) {
  for (int trial = 0; trial < 30; ++trial) {
    Rng rng(1304, {static_cast<std::uint64_t>(trial)});
    const int n = 2 + trial % 2;
    const Eigen::MatrixXd believed = random_anchors(rng, n, n + 2);
    const PairSet pairs = trial % 3 == 0 ? PairSet::reference_to(1) : PairSet::all_pairs();
    const DistanceCoupledEstimator estimator(believed, pairs);
    const bool orthogonal = trial % 4 == 0;
    const Eigen::MatrixXd T =
        orthogonal ? dcoupling::testing::random_rotation(rng, n)
                   : Eigen::MatrixXd(Eigen::MatrixXd::Identity(n, n) + random_matrix(rng, n, n, 0.6));
    const AffineTransform world_T_anchor{T, random_matrix(rng, n, 1, 4.0)};
    const Eigen::MatrixXd world = world_T_anchor.apply(believed);

    const auto list = estimator.pairs();
    Eigen::VectorXd stacked(static_cast<Eigen::Index>(list.size()));
    for (std::size_t r = 0; r < list.size(); ++r) {
      const auto [i, j] = list[r];
      stacked[static_cast<Eigen::Index>(r)] =
          (T * believed.col(i)).squaredNorm() - believed.col(i).squaredNorm() -
          (T * believed.col(j)).squaredNorm() + believed.col(j).squaredNorm();
    }
    const Eigen::VectorXd c_T = estimator.matrix_K() * stacked;
    EXPECT_EIGEN_NEAR(placement_estimate_offset(estimator, world_T_anchor), c_T, 1e-10) << "trial " << trial;
    if (orthogonal) {
      EXPECT_LT(c_T.norm(), 1e-10);
    }

    for (int k = 0; k < 3; ++k) {
      const Eigen::VectorXd x = random_matrix(rng, n, 1, 12.0);
      const Eigen::VectorXd expected = T.transpose() * (x - world_T_anchor.translation) + c_T;
      EXPECT_EIGEN_NEAR(estimator.estimate(exact_distances(world, x)), expected, 1e-9) << "trial " << trial;
    }
  }
}

// §3.2-3.3: u(x) = C (x̃(x) - x_eq) is affine with matrix C T^T (not the paper's T^T C) and
// vanishes at x* = r + T^-T (x_eq - c_T); in 2-D with C = alpha I and T = R(theta) the
// eigenvalues are alpha e^{-+ i theta}: stable iff cos theta > 0 (eq:region_of_attraction_homing).
TEST(Theory, ClosedLoopIsCTransposeTAndVanishesAtThePredictedEquilibrium) {
  for (int trial = 0; trial < 30; ++trial) {
    Rng rng(1305, {static_cast<std::uint64_t>(trial)});
    const int n = 2 + trial % 2;
    const Eigen::MatrixXd believed = random_anchors(rng, n, n + 3);
    const DistanceCoupledEstimator estimator(believed);
    const Eigen::MatrixXd T = Eigen::MatrixXd::Identity(n, n) + random_matrix(rng, n, n, 0.6);
    if (std::abs(T.determinant()) < 0.2) continue;  // keep x* well conditioned
    const AffineTransform world_T_anchor{T, random_matrix(rng, n, 1, 4.0)};
    const HomingController controller{-(Eigen::MatrixXd::Identity(n, n) + random_matrix(rng, n, n, 0.5))};
    const Eigen::MatrixXd& C = controller.gain;
    const Eigen::VectorXd target = random_matrix(rng, n, 1, 3.0);
    const Eigen::MatrixXd world = world_T_anchor.apply(believed);
    auto command = [&](const Eigen::VectorXd& x) -> Eigen::VectorXd {
      return C * (estimator.estimate(exact_distances(world, x)) - target);
    };

    const HomingPrediction prediction = predict_homing(estimator, world_T_anchor, controller);
    EXPECT_EIGEN_NEAR(prediction.closed_loop_matrix, Eigen::MatrixXd(C * T.transpose()), 1e-14);
    EXPECT_GT((C * T.transpose() - T.transpose() * C).norm(), 1e-3);  // the two orders differ here
    const Eigen::VectorXd equilibrium = predicted_equilibrium(prediction, world_T_anchor, target);
    EXPECT_LT(command(equilibrium).norm(), 1e-9 * (1.0 + equilibrium.norm())) << "trial " << trial;
    const Eigen::VectorXd step = random_matrix(rng, n, 1, 5.0);
    EXPECT_EIGEN_NEAR(Eigen::VectorXd(command(equilibrium + step) - command(equilibrium)),
                      Eigen::VectorXd(C * T.transpose() * step), 1e-9);
  }
  for (int k = -12; k <= 12; ++k) {
    const double theta = k * std::numbers::pi / 12.0 + 0.01;
    Eigen::MatrixXd anchors(2, 3);
    anchors << -5, 5, 0, -5, -5, 5;
    const HomingPrediction prediction =
        predict_homing(DistanceCoupledEstimator(anchors),
                       {rotation_2d(theta * 180.0 / std::numbers::pi), Eigen::Vector2d(1, 2)},
                       HomingController::scalar(-5.0, 2));
    EXPECT_EQ(prediction.stable, std::cos(theta) > 0.0) << "theta " << theta;
    EXPECT_NEAR(prediction.eigenvalues.front().real(), -5.0 * std::cos(theta), 1e-12);
    EXPECT_NEAR(std::abs(prediction.eigenvalues.front().imag()), 5.0 * std::abs(std::sin(theta)), 1e-12);
  }
}

// §4.3: at X_eq the Jacobian is block triangular over translations, affine deformations and
// the rest, so for every pair set and every gain C its spectrum is n(n+1)/2 zeros, the
// n(n+1)/2 sums lambda_i + lambda_j (i <= j) of C's eigenvalues, and each lambda_i of C
// m - n - 1 times. (C = alpha I, all pairs: 0, 2 alpha, alpha; test_formation_linearization.cpp.)
TEST(Theory, FormationLinearizationSpectrumComesFromTheGainAlone) {
  for (int trial = 0; trial < 8; ++trial) {
    Rng rng(1306, {static_cast<std::uint64_t>(trial)});
    const int n = 2 + trial % 2, m = n + 1 + trial % 4;
    const Eigen::MatrixXd target = random_matrix(rng, n, m, 10.0);
    const Eigen::MatrixXd gain = -(Eigen::MatrixXd::Identity(n, n) + random_matrix(rng, n, n, 0.6));
    const PairSet pairs = trial % 2 ? PairSet::reference_to(m - 1) : PairSet::all_pairs();
    const FormationProblem problem{DistanceCoupledFormation(target, gain, pairs), {}};
    const FormationLinearization lin = linearize_formation(problem.controller);

    const Eigen::VectorXcd lambda = Eigen::EigenSolver<Eigen::MatrixXd>(gain, false).eigenvalues();
    std::vector<std::complex<double>> expected(static_cast<std::size_t>(n * (n + 1) / 2), 0.0);
    for (int i = 0; i < n; ++i)
      for (int j = i; j < n; ++j) expected.push_back(lambda[i] + lambda[j]);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < m - n - 1; ++k) expected.push_back(lambda[i]);
    ASSERT_EQ(expected.size(), lin.eigenvalues.size());
    // Match the two multisets greedily: each expected value takes the nearest unused eigenvalue.
    std::vector<bool> used(lin.eigenvalues.size(), false);
    for (const auto& z : expected) {
      std::size_t best = 0;
      double best_distance = std::numeric_limits<double>::infinity();
      for (std::size_t e = 0; e < lin.eigenvalues.size(); ++e)
        if (!used[e] && std::abs(lin.eigenvalues[e] - z) < best_distance)
          best = e, best_distance = std::abs(lin.eigenvalues[e] - z);
      used[best] = true;
      EXPECT_LT(best_distance, 1e-6) << "trial " << trial << " n=" << n << " m=" << m
                                     << " pairs=" << pairs.describe() << ": no eigenvalue near " << z;
    }
  }
}
