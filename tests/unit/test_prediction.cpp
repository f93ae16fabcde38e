// Predictions you can trust: the shared verdict (stable / marginal / unstable) with a
// tolerance scaled to the matrix, defective eigenvalues on the axis, the integrator check,
// per-law sweep predictions and the rotated-start linearisation.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <complex>
#include <numbers>

#include "dcoupling/analysis/formation_linearization.hpp"
#include "dcoupling/analysis/stability.hpp"
#include "dcoupling/sim/homing_scenario.hpp"
#include "dcoupling/sim/integrator.hpp"
#include "dcoupling/studies/formation_prediction.hpp"
#include "dcoupling/studies/sweep.hpp"
#include "eigen_testing.hpp"
#include "formation_law_fixtures.hpp"

using namespace dcoupling;
using dcoupling::testing::random_matrix;

namespace {

HomingScenario homing(const Eigen::MatrixXd& gain, double rotation_deg) {
  HomingScenario s;
  s.believed_anchors.resize(2, 3);
  s.believed_anchors << -5, 5, 0, -5, -5, 5;
  s.world_T_anchor = {rotation_2d(rotation_deg), Eigen::Vector2d::Zero()};
  s.gain = gain;
  s.starts = Eigen::Vector2d(1, 1);
  s.targets = Eigen::Vector2d(0, 0);
  return s;
}

Eigen::MatrixXd square() { return (Eigen::MatrixXd(2, 4) << -5, 5, 5, -5, -5, -5, 5, 5).finished(); }

FormationScenario square_formation(std::string_view law, const Eigen::MatrixXd& gain) {
  FormationScenario s;
  s.formation = square();
  s.law = dcoupling::testing::law_named(law, gain, 0.05);
  s.start.perturbation = 0.1;
  return s;
}

// A real matrix with a chosen spectrum: V diag-blocks V^{-1}, V random (well conditioned).
Eigen::MatrixXd with_spectrum(Rng& rng, const std::vector<std::complex<double>>& pairs_and_reals) {
  const int size = [&] {
    int s = 0;
    for (const auto& z : pairs_and_reals) s += z.imag() != 0.0 ? 2 : 1;
    return s;
  }();
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(size, size);
  int k = 0;
  for (const auto& z : pairs_and_reals) {
    if (z.imag() != 0.0) {
      D(k, k) = D(k + 1, k + 1) = z.real();
      D(k, k + 1) = z.imag();
      D(k + 1, k) = -z.imag();
      k += 2;
    } else {
      D(k, k) = z.real();
      k += 1;
    }
  }
  const Eigen::MatrixXd V = Eigen::MatrixXd::Identity(size, size) + 0.3 * random_matrix(rng, size, size);
  return V * D * V.inverse();
}

}  // namespace

TEST(Verdict, RotationNinetyAndMinus270AreTheSameMarginalLoop) {
  const Eigen::MatrixXd C = -Eigen::MatrixXd::Identity(2, 2);
  for (double deg : {90.0, -270.0, 270.0, -90.0, 450.0}) {
    const PreparedHoming p = prepare_homing(homing(C, deg));
    EXPECT_EQ(p.prediction.verdict, Verdict::marginal) << deg;
    EXPECT_FALSE(p.prediction.stable) << deg;
    EXPECT_FALSE(p.prediction.stability.polynomial_growth) << deg;
    EXPECT_EQ(p.prediction.stability.describe(), "marginal") << deg;
  }
  EXPECT_EQ(prepare_homing(homing(C, 89.0)).prediction.verdict, Verdict::stable);
  EXPECT_EQ(prepare_homing(homing(C, 91.0)).prediction.verdict, Verdict::unstable);
}

TEST(Verdict, ZeroGainStandsStillAndIsMarginalNotUnstable) {
  const PreparedHoming p = prepare_homing(homing(Eigen::MatrixXd::Zero(2, 2), 0.0));
  EXPECT_EQ(p.prediction.verdict, Verdict::marginal);
  EXPECT_FALSE(p.prediction.stability.polynomial_growth);  // C = 0 is diagonal: nothing grows
}

// Oracle: matrices built with a known spectrum; the verdict is the sign of the largest real
// part whenever it is clearly away from 0, whatever the matrix's scale.
TEST(Verdict, MatchesAKnownSpectrumAtEveryScale) {
  for (int trial = 0; trial < 200; ++trial) {
    Rng rng(801, {static_cast<std::uint64_t>(trial)});
    const double scale = std::pow(10.0, rng.uniform(-6, 6));
    std::vector<std::complex<double>> spectrum;
    const int blocks = 1 + static_cast<int>(rng.uniform(0, 3));
    double largest = -1e300;
    for (int b = 0; b < blocks; ++b) {
      const double re = rng.uniform(-1, 1) * (rng.uniform01() < 0.3 ? 0.0 : 1.0);
      const double im = rng.uniform01() < 0.5 ? 0.0 : rng.uniform(0.2, 2);
      spectrum.push_back({re, im});
      largest = std::max(largest, re);
    }
    const Eigen::MatrixXd J = scale * with_spectrum(rng, spectrum);
    const StabilityClassification c = classify_stability(J);
    const Verdict expected = largest > 1e-3    ? Verdict::unstable
                             : largest < -1e-3 ? Verdict::stable
                                               : Verdict::marginal;
    if (std::abs(largest) > 1e-3 || largest == 0.0) {
      EXPECT_EQ(c.verdict, expected) << "trial " << trial << " scale " << scale << " largest " << largest;
    }
  }
}

// A 2 x 2 Jordan block at 0 (and at ±i w) is split by rounding to about sqrt(eps) |J|: still
// marginal, flagged as polynomial growth; a diagonalisable matrix with the same eigenvalues is not.
TEST(Verdict, DefectiveEigenvaluesOnTheAxisAreMarginalWithPolynomialGrowth) {
  for (double scale : {1e-3, 1.0, 5.0, 1e4}) {
    Rng rng(802);
    const Eigen::MatrixXd V = Eigen::MatrixXd::Identity(4, 4) + 0.3 * random_matrix(rng, 4, 4);
    Eigen::MatrixXd jordan = Eigen::MatrixXd::Zero(4, 4);
    jordan(0, 1) = 1.0;  // 0 twice, one eigenvector
    jordan(2, 2) = -1.0;
    jordan(3, 3) = -2.0;
    const StabilityClassification c = classify_stability(scale * V * jordan * V.inverse());
    EXPECT_EQ(c.verdict, Verdict::marginal) << scale;
    EXPECT_TRUE(c.polynomial_growth) << scale;
    EXPECT_EQ(c.describe(), "marginal (polynomial growth)");
    jordan(0, 1) = 0.0;  // semisimple 0 twice
    const StabilityClassification d = classify_stability(scale * V * jordan * V.inverse());
    EXPECT_EQ(d.verdict, Verdict::marginal) << scale;
    EXPECT_FALSE(d.polynomial_growth) << scale;
  }
  // A Jordan block on ±2i: [[R, I], [0, R]] with R the rotation generator.
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(4, 4);
  J(0, 1) = J(2, 3) = 2.0;
  J(1, 0) = J(3, 2) = -2.0;
  J(0, 2) = J(1, 3) = 1.0;
  Rng rng(803);
  const Eigen::MatrixXd V = Eigen::MatrixXd::Identity(4, 4) + 0.3 * random_matrix(rng, 4, 4);
  const StabilityClassification c = classify_stability(V * J * V.inverse());
  EXPECT_EQ(c.verdict, Verdict::marginal);
  EXPECT_TRUE(c.polynomial_growth);
  // A real part of 1e-4 beside the axis is not rounding: unstable.
  EXPECT_EQ(classify_stability(V * (J + 1e-4 * Eigen::MatrixXd::Identity(4, 4)) * V.inverse()).verdict,
            Verdict::unstable);
}

// The case: C = [[0, 5], [-5, 0]] in a formation gives a zero eigenvalue in a
// Jordan block besides the rigid motions; the simulation's error grows (not exponentially).
TEST(Verdict, SkewFormationGainIsMarginalWithPolynomialGrowth) {
  const Eigen::MatrixXd C = (Eigen::MatrixXd(2, 2) << 0, 5, -5, 0).finished();
  const FormationProblem problem = prepare_formation(square_formation(DistanceCoupledFormation::name, C));
  const FormationLinearization lin = linearize_formation(problem.controller);
  EXPECT_EQ(lin.verdict, Verdict::marginal);
  EXPECT_TRUE(lin.stability.polynomial_growth);
  EXPECT_TRUE(lin.marginal);
  EXPECT_FALSE(lin.locally_stable);
  EXPECT_EQ(lin.largest_transverse_real_part, 0.0);
}

TEST(Integrator, EulerAtHalfAStepDestabilisesAStableLoopAndTheLargestStableDtIsTwoOverFive) {
  const PreparedHoming p = prepare_homing(homing(-5 * Eigen::MatrixXd::Identity(2, 2), 0.0));
  ASSERT_EQ(p.prediction.verdict, Verdict::stable);
  const IntegratorCheck euler = check_integrator(p.prediction.stability, Integrator::euler, 0.5);
  EXPECT_FALSE(euler.stable);
  EXPECT_DOUBLE_EQ(euler.worst_amplification, 1.5);
  EXPECT_NEAR(euler.largest_stable_dt, 0.4, 1e-15);  // |1 - 5 dt| < 1
  EXPECT_TRUE(check_integrator(p.prediction.stability, Integrator::euler, 0.39).stable);
  EXPECT_TRUE(check_integrator(p.prediction.stability, Integrator::rk4, 0.5).stable);  // RK4 reaches 2.785/5
}

// Oracle: the integrator itself. Iterating integrate_step on x' = J x decays just below the
// reported largest stable dt and grows just above it, for Euler and RK4, random stable J.
TEST(Integrator, LargestStableDtSeparatesDecayFromGrowthOfTheRealIntegrator) {
  for (int trial = 0; trial < 40; ++trial) {
    Rng rng(804, {static_cast<std::uint64_t>(trial)});
    const double angle = rng.uniform(0, 80) * std::numbers::pi / 180;
    const double radius = rng.uniform(0.5, 10);
    const Eigen::MatrixXd J = with_spectrum(
        rng, {{-radius * std::cos(angle), radius * std::sin(angle)}, {-rng.uniform(0.1, 0.4) * radius, 0}});
    const StabilityClassification c = classify_stability(J);
    ASSERT_EQ(c.verdict, Verdict::stable);
    for (Integrator integrator : {Integrator::euler, Integrator::rk4}) {
      const double dt_max = check_integrator(c, integrator, 1e-3).largest_stable_dt;
      ASSERT_GT(dt_max, 0.0);
      const auto run = [&](double dt) {
        Eigen::VectorXd x = Eigen::VectorXd::Ones(J.rows());
        IntegratorWorkspace<Eigen::VectorXd> ws;
        ws.resize_like(x);
        for (int step = 0; step < 20000 && x.norm() < 1e6; ++step)
          integrate_step(
              integrator, [&](const Eigen::VectorXd& y, Eigen::VectorXd& dy, int) { dy.noalias() = J * y; },
              x, dt, ws);
        return x.norm();
      };
      EXPECT_LT(run(0.97 * dt_max), 1e-3) << "trial " << trial << " " << to_string(integrator);
      EXPECT_GT(run(1.03 * dt_max), 1e3) << "trial " << trial << " " << to_string(integrator);
      EXPECT_TRUE(check_integrator(c, integrator, 0.97 * dt_max).stable);
      EXPECT_FALSE(check_integrator(c, integrator, 1.03 * dt_max).stable);
    }
  }
}

TEST(Integrator, RigidModesOfAFormationAreNotCounted) {
  const FormationProblem problem = prepare_formation(
      square_formation(DistanceCoupledFormation::name, -5 * Eigen::MatrixXd::Identity(2, 2)));
  const FormationLinearization lin = linearize_formation(problem.controller);
  // Eigenvalues -5 and -10 besides the zeros: Euler is stable for dt < 2/10.
  EXPECT_NEAR(check_integrator(lin.stability, Integrator::euler, 0.01).largest_stable_dt, 0.2, 1e-9);
  EXPECT_TRUE(check_integrator(lin.stability, Integrator::euler, 0.19).stable);
  EXPECT_FALSE(check_integrator(lin.stability, Integrator::euler, 0.21).stable);
}

// The gradient law is rotation-equivariant: its linearisation at R X_eq has X_eq's spectrum,
// so its sweep prediction is the same at every angle (stable: the complete graph is rigid).
TEST(SweepPrediction, GradientLawIsPredictedFromItsOwnLinearisationAtEveryAngle) {
  const FormationScenario s = square_formation(GradientFormation::name, {});
  const FormationProblem problem = prepare_formation(s);
  for (double deg = -360; deg <= 360; deg += 15) {
    const SweepPoint point{0, 0, deg, 0.1};
    EXPECT_EQ(formation_sweep_prediction(problem, s, point, true), Verdict::stable) << deg;
    const FormationLinearization rotated =
        linearize_formation(problem.controller, sweep_rotation_matrix(2, deg) * square());
    const FormationLinearization at_target = linearize_formation(problem.controller);
    for (std::size_t i = 0; i < rotated.eigenvalues.size(); ++i)
      EXPECT_NEAR(std::abs(rotated.eigenvalues[i] - at_target.eigenvalues[i]), 0.0, 1e-12) << deg;
  }
}

// Distance-coupled: U(R X) = C (X̃(X) - X_eq), so the loop at R X_eq is J (I ⊗ Rᵀ); its
// verdict is computed from that Jacobian, and with C = alpha I it is the band cos(theta) > 0.
TEST(SweepPrediction, DistanceCoupledFormationUsesTheRotatedEquilibrium) {
  const FormationScenario s =
      square_formation(DistanceCoupledFormation::name, -5 * Eigen::MatrixXd::Identity(2, 2));
  const FormationProblem problem = prepare_formation(s);
  const FormationLinearization at_target = linearize_formation(problem.controller);
  for (double deg = -355; deg <= 360; deg += 10) {
    const Eigen::MatrixXd R = sweep_rotation_matrix(2, deg);
    const FormationLinearization lin = linearize_formation(problem.controller, R * square());
    Eigen::MatrixXd blockR = Eigen::MatrixXd::Zero(8, 8);
    for (int k = 0; k < 4; ++k) blockR.block(2 * k, 2 * k, 2, 2) = R.transpose();
    EXPECT_EIGEN_NEAR(lin.jacobian, Eigen::MatrixXd(at_target.jacobian * blockR), 1e-12);
    const double c = std::cos(deg * std::numbers::pi / 180);
    EXPECT_EQ(formation_sweep_prediction(problem, s, {0, 0, deg, 0.1}, true),
              c > 0 ? Verdict::stable : Verdict::unstable)
        << deg;
  }
}

TEST(SweepPrediction, PerturbationOnlyFormationSweepUsesTheScenarioStartRotation) {
  FormationScenario s =
      square_formation(DistanceCoupledFormation::name, -5 * Eigen::MatrixXd::Identity(2, 2));
  s.start.rotation = rotation_2d(120);
  const FormationProblem problem = prepare_formation(s);
  EXPECT_EQ(formation_sweep_prediction(problem, s, {0, 0, 0.0, 0.1}, false), Verdict::unstable);
  // A swept rotation composes with it: 120 + (-90) = 30 degrees.
  EXPECT_EQ(formation_sweep_prediction(problem, s, {0, 0, -90.0, 0.1}, true), Verdict::stable);
  EXPECT_EIGEN_NEAR(formation_trial_rotation(s, {0, 0, -90.0, 0.1}, true), Eigen::MatrixXd(rotation_2d(30)),
                    1e-15);
}

TEST(SweepPrediction, SweptRotationComposesWithTheScenarioAnchorError) {
  HomingScenario s = homing(-5 * Eigen::MatrixXd::Identity(2, 2), 60);
  s.world_T_anchor.translation = Eigen::Vector2d(1, 2);
  const AffineTransform composed = with_rotation(s.world_T_anchor, 60);
  EXPECT_EIGEN_NEAR(composed.linear, Eigen::MatrixXd(rotation_2d(120)), 1e-15);
  EXPECT_EIGEN_NEAR(composed.translation, Eigen::VectorXd(Eigen::Vector2d(1, 2)), 0.0);
  EXPECT_EQ(homing_sweep_prediction(s, {0, 0, 60, 0}, false), Verdict::unstable);  // 120 in total
  EXPECT_EQ(homing_sweep_prediction(s, {0, 0, -30, 0}, false), Verdict::stable);   // 30
  EXPECT_EQ(homing_sweep_prediction(s, {0, 0, 30, 0}, false), Verdict::marginal);  // 90
  EXPECT_EQ(homing_sweep_prediction(s, {0, 0, 30, 0}, true), Verdict::stable);     // the scenario's own 60
}

TEST(FormationPrediction, RotatedStartIsLinearisedAtBothEquilibria) {
  FormationScenario s =
      square_formation(DistanceCoupledFormation::name, -5 * Eigen::MatrixXd::Identity(2, 2));
  s.start.rotation = rotation_2d(120);
  s.start.translation = Eigen::Vector2d(3, -4);
  const FormationProblem problem = prepare_formation(s);
  SimulationOptions options;
  s.start.perturbation = 0.0;  // X(0) = R X_eq + r exactly: its Kabsch rotation is R
  const auto prediction = predict_formation(problem, s, options, formation_start(s, 1));
  ASSERT_TRUE(prediction);
  EXPECT_EQ(prediction->at_target.verdict, Verdict::stable);
  ASSERT_TRUE(prediction->at_start);
  EXPECT_EQ(prediction->at_start->verdict, Verdict::unstable);
  EXPECT_EQ(prediction->deciding().verdict, Verdict::unstable);
  Eigen::MatrixXd expected = rotation_2d(120) * square();
  expected.colwise() += Eigen::Vector2d(3, -4);
  EXPECT_EIGEN_NEAR(prediction->start_equilibrium, expected, 1e-14);
  // Unrotated start: only X_eq.
  s.start.rotation.resize(0, 0);
  s.start.translation.resize(0);
  EXPECT_FALSE(predict_formation(problem, s, options, formation_start(s, 1))->at_start);
}
