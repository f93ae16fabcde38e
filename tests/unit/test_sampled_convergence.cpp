// Sampled-data convergence is judged on the whole state the loop carries, at sample instants,
// for every body and both tasks (a held command can carry an agent through x* between
// samples), and the stable rotation band of a formation in the cases with a closed form: the gradient law's
// full circle and a general gain, whose band is where C R(θ)ᵀ and the affine block B -> C (RᵀB + BᵀR) are
// Hurwitz (docs/theory.md §4.4).
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <complex>

#include "dcoupling/analysis/formation_linearization.hpp"
#include "dcoupling/geometry/transform.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/homing_scenario.hpp"
#include "formation_law_fixtures.hpp"

using namespace dcoupling;

namespace {

HomingScenario homing(double gain, const AgentModel& model, SampledControl control) {
  HomingScenario s;
  s.believed_anchors.resize(2, 3);
  s.believed_anchors << -5, 5, 0, -5, -5, 5;
  s.world_T_anchor = AffineTransform::identity(2);
  s.gain = gain * Eigen::MatrixXd::Identity(2, 2);
  s.pairs = PairSet::all_pairs();
  s.starts = Eigen::Vector2d(3, 4);
  s.targets = Eigen::Vector2d(0, 0);
  s.model = model;
  s.control = control;
  return s;
}

SimulationOptions options(double duration) {
  SimulationOptions o;
  o.dt = 0.01;
  o.duration = duration;
  return o;  // converged_below 1e-9, diverged_above 1e6
}

FormationScenario square(double gain, SampledControl control) {
  FormationScenario f;
  f.formation.resize(2, 4);
  f.formation << 0, 10, 10, 0, 0, 0, 10, 10;
  f.law = dcoupling::testing::law_named(DistanceCoupledFormation::name,
                                        gain * Eigen::MatrixXd::Identity(2, 2), 0.01);
  f.start.perturbation = 0.5;
  f.control = control;
  return f;
}

}  // namespace

// For each body: a loop the lifted Schur test calls unstable never ends `converged`, and a
// stable one converges at a whole number of periods.
TEST(SampledConvergence, HomingOutcomeFollowsTheSampledVerdictForEveryBody) {
  for (const AgentModel& dynamics :
       {AgentModel{}, AgentModel{DoubleIntegratorBody{.damping = 4.0 * Eigen::MatrixXd::Identity(2, 2)}},
        AgentModel{UnicycleBody{.offset = 0.2}}}) {
    for (const SampledControl control :
         {SampledControl{0.5, 0}, SampledControl{0.2, 2}, SampledControl{0.05, 1}}) {
      const PreparedHoming p = prepare_homing(homing(-5.0, dynamics, control));
      ASSERT_TRUE(p.prediction.sampled);
      const Verdict verdict = p.prediction.sampled->verdict;
      ASSERT_NE(verdict, Verdict::marginal);
      const HomingResult r = simulate_homing(p.problem, p.agents, options(60.0), 1);
      const std::string what = std::string(dynamics.name()) + " T " + std::to_string(control.period) + " d " +
                               std::to_string(control.delay);
      if (verdict == Verdict::stable) {
        EXPECT_EQ(r.status, RunStatus::converged) << what;
        EXPECT_EQ(r.steps % control.steps_per_period(0.01), 0) << what;
      } else {
        EXPECT_NE(r.status, RunStatus::converged) << what;
        EXPECT_GT(r.agents[0].final_V, 25.0) << what;  // further from x* than the start
      }
    }
  }
}

// Formation, single integrator: with C = alpha I the sampled loop without delay is stable iff
// T |2 alpha| < 2 (the affine modes, 2 alpha, decide); at T = 0.25 and alpha = -5 they grow by
// 1.5 per period, and the run must not be `converged`; at T = 0.1 it converges at a sample
// instant (the whole-state test: W alone fell below 1e-9 at step 298, mid-period).
TEST(SampledConvergence, FormationOutcomeFollowsTheSampledVerdict) {
  for (const double period : {0.1, 0.25}) {
    const FormationScenario f = square(-5.0, {period, 0});
    const FormationProblem problem = prepare_formation(f);
    const FormationResult r = simulate_formation(problem, formation_start(f, 2), options(60.0), 2);
    if (period < 0.2) {
      EXPECT_EQ(r.status, RunStatus::converged);
      EXPECT_EQ(r.steps % f.control.steps_per_period(0.01), 0) << r.steps;
    } else {  // the quadratic law bounds the growth here: W rises to ~18, no divergence
      EXPECT_NE(r.status, RunStatus::converged);
      EXPECT_GT(r.final_W, 10.0 * r.initial_W);
    }
  }
}

// The gradient law is rotation-equivariant: every θ is alike.
TEST(StableRotationBand, TheGradientLawIsStableAtEveryRotation) {
  FormationScenario f = square(-5.0, {});
  f.law = dcoupling::testing::law_named(GradientFormation::name, Eigen::MatrixXd(), 0.05);
  const FormationProblem problem = prepare_formation(f);
  const StableRotationBand band = stable_rotation_band(problem.controller, {}, {}, 12.0);
  ASSERT_TRUE(band.computed);
  EXPECT_TRUE(band.full_circle);
  EXPECT_EQ(band.lower_deg, -180.0);
  EXPECT_EQ(band.upper_deg, 180.0);
}

// A general gain: the rest block is C R(θ)ᵀ, the affine block B -> C (RᵀB + BᵀR) (4 x 4 on
// vec B). Both built here, their spectra scanned on a fine grid: the band's ends must lie
// where the larger of their largest real parts crosses 0.
TEST(StableRotationBand, AGeneralGainHasTheBandOfItsTwoBlocks) {
  Eigen::Matrix2d C;
  C << -3, 1.5, -0.5, -1;
  FormationScenario f = square(-1.0, {});
  f.law = dcoupling::testing::law_named(DistanceCoupledFormation::name, C, 0.01);
  const FormationProblem problem = prepare_formation(f);
  auto largest = [&](double theta) {
    const Eigen::Matrix2d R = rotation_2d(theta);
    double worst = Eigen::Matrix2d(C * R.transpose()).eigenvalues().real().maxCoeff();
    Eigen::Matrix4d affine;  // column j: vec(C (Rᵀ E_j + E_jᵀ R)), E_j the j-th unit matrix
    for (int j = 0; j < 4; ++j) {
      Eigen::Matrix2d E = Eigen::Matrix2d::Zero();
      E(j % 2, j / 2) = 1.0;
      const Eigen::Matrix2d image = C * (R.transpose() * E + E.transpose() * R);
      affine.col(j) = Eigen::Map<const Eigen::Vector4d>(image.data());
    }
    // One eigenvalue of the affine block is the rotation's 0 (a rigid mode): set aside.
    Eigen::Vector4cd eig = affine.eigenvalues();
    int zero = 0;
    for (int i = 1; i < 4; ++i)
      if (std::abs(eig[i]) < std::abs(eig[zero])) zero = i;
    for (int i = 0; i < 4; ++i)
      if (i != zero) worst = std::max(worst, eig[i].real());
    return worst;
  };
  const StableRotationBand band = stable_rotation_band(problem.controller, {}, {}, 0.0);
  ASSERT_TRUE(band.computed);
  ASSERT_FALSE(band.full_circle);
  for (const double end : {band.lower_deg, band.upper_deg}) {
    const double inward = end < 0 ? 1e-4 : -1e-4;
    EXPECT_LT(largest(end + inward), 0.0) << end;
    EXPECT_GT(largest(end - inward), 0.0) << end;
  }
  EXPECT_GT(band.margin_deg(0.0), 0.0);
  EXPECT_LT(band.margin_deg(band.upper_deg + 1.0), 0.0);
  EXPECT_NEAR(band.margin_deg(band.upper_deg - 0.5), 0.5, 1e-9);
}

// 3-D: no band (a rotation is not one angle), and the reason is given.
TEST(StableRotationBand, ThreeDimensionalFormationsHaveNoBand) {
  FormationScenario f;
  f.formation.resize(3, 4);
  f.formation << 0, 10, 0, 0, 0, 0, 10, 0, 0, 0, 0, 10;
  f.law =
      dcoupling::testing::law_named(DistanceCoupledFormation::name, -Eigen::MatrixXd::Identity(3, 3), 0.01);
  const StableRotationBand band = stable_rotation_band(prepare_formation(f).controller, {}, {}, 0.0);
  EXPECT_FALSE(band.computed);
  EXPECT_NE(band.note.find("3-D"), std::string::npos) << band.note;
}
