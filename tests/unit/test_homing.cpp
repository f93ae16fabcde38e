// Homing controller (eq:distance-coupled_control), its prediction under anchor placement
// error, and the simulator, checked against continuous-time and discrete-time oracles.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <numbers>
#include <optional>

#include "dcoupling/sim/homing_scenario.hpp"
#include "eigen_testing.hpp"

using namespace dcoupling;
using dcoupling::testing::random_matrix;

namespace {

Eigen::MatrixXd paper_anchors() {
  Eigen::MatrixXd a(2, 3);
  a << -5, 5, 0, -5, -5, 5;
  return a;
}

HomingScenario scenario_2d(double rotation_deg, Eigen::Vector2d r, Eigen::Vector2d start,
                           Eigen::Vector2d target, double alpha = -5.0) {
  HomingScenario s;
  s.believed_anchors = paper_anchors();
  s.world_T_anchor = {rotation_2d(rotation_deg), r};
  s.gain = alpha * Eigen::MatrixXd::Identity(2, 2);
  s.starts = start;
  s.targets = target;
  return s;
}

// Records V at every step.
struct VRecorder : HomingObserver {
  std::vector<double> t, V;
  std::vector<Eigen::VectorXd> x, estimate;
  void on_sample(double time, int, const Eigen::VectorXd& position, const Eigen::VectorXd& est,
                 double v) override {
    t.push_back(time);
    V.push_back(v);
    x.push_back(position);
    estimate.push_back(est);
  }
};

SimulationOptions options(Integrator integrator, double dt, double duration) {
  SimulationOptions o;
  o.integrator = integrator;
  o.dt = dt;
  o.duration = duration;
  o.converged_below = 0.0;
  return o;
}

}  // namespace

TEST(Homing, RK4FollowsContinuousExponentialDecay) {
  const double alpha = -5.0;
  const auto prepared = prepare_homing(scenario_2d(0, {0, 0}, {3, 4}, {0.5, -1}, alpha));
  VRecorder rec;
  simulate_homing(prepared.problem, prepared.agents, options(Integrator::rk4, 1e-3, 1.0), 1, &rec);
  ASSERT_GT(rec.V.size(), 900u);
  const double V0 = rec.V.front();
  EXPECT_NEAR(V0, (Eigen::Vector2d(3, 4) - Eigen::Vector2d(0.5, -1)).squaredNorm(), 1e-12);
  for (std::size_t i = 0; i < rec.V.size(); i += 50)
    EXPECT_NEAR(rec.V[i] / (V0 * std::exp(2 * alpha * rec.t[i])), 1.0, 1e-10) << "t=" << rec.t[i];
}

TEST(Homing, EulerContractsByExactlyOnePlusAlphaDtSquaredPerStep) {
  for (double alpha : {-5.0, -0.5, -30.0}) {
    const double dt = 0.01;
    const auto prepared = prepare_homing(scenario_2d(0, {0, 0}, {-7, 2}, {1, 1}, alpha));
    VRecorder rec;
    simulate_homing(prepared.problem, prepared.agents, options(Integrator::euler, dt, 0.5), 1, &rec);
    const double factor = (1 + alpha * dt) * (1 + alpha * dt);
    // Until V nears the estimate's rounding floor (|x - x*| ~ 1e-14).
    for (std::size_t i = 1; i < rec.V.size() && rec.V[i] > 1e-12; ++i)
      EXPECT_NEAR(rec.V[i] / rec.V[i - 1], factor, 1e-9) << "alpha=" << alpha << " step " << i;
  }
}

TEST(Homing, ExactEstimateEqualsTruthWithoutPlacementError) {
  const auto prepared = prepare_homing(scenario_2d(0, {0, 0}, {3, 4}, {0, 0}));
  VRecorder rec;
  simulate_homing(prepared.problem, prepared.agents, options(Integrator::euler, 0.01, 1.0), 1, &rec);
  for (std::size_t i = 0; i < rec.x.size(); ++i) EXPECT_EIGEN_NEAR(rec.estimate[i], rec.x[i], 1e-11);
}

TEST(Homing, Rotation45ConvergesToRotatedTargetPlusTranslation) {
  const Eigen::Vector2d r(1, 2), target(1.5, -0.5);
  const auto prepared = prepare_homing(scenario_2d(45, r, {3, 4}, target));
  EXPECT_TRUE(prepared.prediction.stable);
  const Eigen::Vector2d expected = rotation_2d(45) * target + r;
  EXPECT_EIGEN_NEAR(prepared.agents[0].equilibrium, expected, 1e-12);
  SimulationOptions o = options(Integrator::rk4, 0.01, 20.0);
  o.converged_below = 1e-18;
  const auto result = simulate_homing(prepared.problem, prepared.agents, o, 1);
  EXPECT_EQ(result.status, RunStatus::converged);
  EXPECT_EIGEN_NEAR(result.agents[0].final_position, expected, 1e-8);
}

TEST(Homing, Rotation135Diverges) {
  const auto prepared = prepare_homing(scenario_2d(135, {0, 0}, {3, 4}, {0, 0}));
  EXPECT_FALSE(prepared.prediction.stable);
  SimulationOptions o = options(Integrator::euler, 0.01, 100.0);
  o.diverged_above = 1e6;
  const auto result = simulate_homing(prepared.problem, prepared.agents, o, 1);
  EXPECT_EQ(result.status, RunStatus::diverged);
  EXPECT_TRUE(result.agents[0].final_position.allFinite());
  EXPECT_GT(result.agents[0].final_position.norm(), 1e6);
  // cos(135°) < 0: eigenvalues alpha e^{±i theta} have real part -5 cos(135°) > 0.
  EXPECT_NEAR(prepared.prediction.eigenvalues.front().real(), -5 * std::cos(135 * std::numbers::pi / 180),
              1e-12);
}

TEST(Homing, TranslationMovesEquilibriumByExactlyR) {
  for (const Eigen::Vector2d& r :
       {Eigen::Vector2d(1, 0), Eigen::Vector2d(-3, 2.5), Eigen::Vector2d(10, -10)}) {
    const Eigen::Vector2d target(0, 0);
    const auto prepared = prepare_homing(scenario_2d(0, r, target, target));
    SimulationOptions o = options(Integrator::euler, 0.01, 20.0);
    o.converged_below = 1e-20;
    const auto result = simulate_homing(prepared.problem, prepared.agents, o, 1);
    EXPECT_EIGEN_NEAR(result.agents[0].final_position, Eigen::VectorXd(target + r), 1e-9);
  }
}

TEST(Homing, GeneralMatrixTConvergesToPredictedEquilibrium) {
  HomingScenario s = scenario_2d(0, {0.5, -1}, {2, 2}, {1, 0});
  s.world_T_anchor.linear << 1.1, 0.2, -0.1, 0.9;
  const auto prepared = prepare_homing(s);
  ASSERT_TRUE(prepared.prediction.stable);
  EXPECT_GT(prepared.prediction.estimate_offset.norm(), 1e-3);  // non-orthogonal T: c_T != 0
  SimulationOptions o = options(Integrator::rk4, 0.01, 30.0);
  o.converged_below = 1e-20;
  const auto result = simulate_homing(prepared.problem, prepared.agents, o, 1);
  EXPECT_EIGEN_NEAR(result.agents[0].final_position, prepared.agents[0].equilibrium, 1e-9);
}

// Seeded random T (rotations and general matrices, 2-D and 3-D) and random C: the
// simulator converges to the predicted equilibrium iff the prediction says stable.
TEST(Homing, PredictionAgreesWithSimulationOnRandomTransformsAndGains) {
  int stable_cases = 0, unstable_cases = 0;
  for (int trial = 0; trial < 120; ++trial) {
    Rng rng(2024, {static_cast<std::uint64_t>(trial)});
    const int n = 2 + trial % 2;
    HomingScenario s;
    s.believed_anchors = random_matrix(rng, n, n + 2, 5.0);
    Eigen::MatrixXd T =
        trial % 3 == 0 ? dcoupling::testing::random_rotation(rng, n)
                       : Eigen::MatrixXd(Eigen::MatrixXd::Identity(n, n) + random_matrix(rng, n, n, 0.8));
    if (std::abs(T.determinant()) < 0.1) continue;
    s.world_T_anchor = {T, random_matrix(rng, n, 1, 3.0)};
    s.gain = -(Eigen::MatrixXd::Identity(n, n) + random_matrix(rng, n, n, 0.7));
    s.starts = random_matrix(rng, n, 1, 5.0);
    s.targets = random_matrix(rng, n, 1, 2.0);
    std::optional<PreparedHoming> maybe;
    try {
      maybe.emplace(prepare_homing(s));
    } catch (const std::invalid_argument&) {
      continue;  // degenerate random anchors
    }
    const PreparedHoming& prepared = *maybe;
    const double margin = prepared.prediction.eigenvalues.front().real();
    if (std::abs(margin) < 0.2) continue;  // too close to the boundary to decide in finite time
    // Long enough for a factor e^{-45} (or e^{+45}) at the slowest mode; dt resolves the fastest.
    double fastest = 0.0;
    for (const auto& z : prepared.prediction.eigenvalues) fastest = std::max(fastest, std::abs(z));
    SimulationOptions o = options(Integrator::rk4, std::min(0.02, 0.2 / fastest), 45.0 / std::abs(margin));
    o.converged_below = 1e-16;
    o.diverged_above = 1e8;
    const auto result = simulate_homing(prepared.problem, prepared.agents, o, 1);
    if (prepared.prediction.stable) {
      ++stable_cases;
      EXPECT_EQ(result.status, RunStatus::converged) << "trial " << trial << " margin " << margin;
      EXPECT_EIGEN_NEAR(result.agents[0].final_position, prepared.agents[0].equilibrium, 1e-6)
          << "trial " << trial;
    } else {
      ++unstable_cases;
      EXPECT_EQ(result.status, RunStatus::diverged) << "trial " << trial << " margin " << margin;
    }
  }
  EXPECT_GT(stable_cases, 20);
  EXPECT_GT(unstable_cases, 10);
}

TEST(Homing, UniformNoiseStaysInANeighbourhoodAndIsReproducible) {
  HomingScenario s = scenario_2d(0, {0, 0}, {8, -6}, {0, 0});
  s.noise = NoiseModel::uniform(1.0);
  const auto prepared = prepare_homing(s);
  const auto o = options(Integrator::euler, 0.01, 10.0);
  VRecorder a, b, c;
  simulate_homing(prepared.problem, prepared.agents, o, 42, &a);
  simulate_homing(prepared.problem, prepared.agents, o, 42, &b);
  simulate_homing(prepared.problem, prepared.agents, o, 43, &c);
  EXPECT_EQ(a.V, b.V);
  EXPECT_NE(a.V, c.V);
  EXPECT_GT(a.V.front(), 99.0);
  // After the transient the agent stays near x_eq but not at it.
  double late_max = 0.0;
  for (std::size_t i = a.V.size() / 2; i < a.V.size(); ++i) late_max = std::max(late_max, a.V[i]);
  EXPECT_LT(late_max, 4.0);
  EXPECT_GT(a.V.back(), 1e-8);
}

TEST(Homing, GaussianNoiseHasTheRequestedSpread) {
  Rng rng(5);
  const NoiseModel noise = NoiseModel::gaussian(0.3);
  double sum = 0, sum_sq = 0;
  const int count = 200000;
  for (int i = 0; i < count; ++i) {
    const double e = noise.sample(rng);
    sum += e;
    sum_sq += e * e;
  }
  EXPECT_NEAR(sum / count, 0.0, 0.003);
  EXPECT_NEAR(std::sqrt(sum_sq / count), 0.3, 0.003);
  Rng u(6);
  const NoiseModel uniform = NoiseModel::uniform(2.5);
  for (int i = 0; i < 10000; ++i) {
    const double e = uniform.sample(u);
    ASSERT_GE(e, -2.5);
    ASSERT_LT(e, 2.5);
  }
}

TEST(Homing, AgentsAreIndependentAndStopOnTheirOwn) {
  HomingScenario s = scenario_2d(0, {0, 0}, {0, 0}, {0, 0});
  s.starts.resize(2, 3);
  s.starts << 1, 4, -9, 1, 0, 3;
  s.targets = Eigen::MatrixXd::Zero(2, 3);
  const auto prepared = prepare_homing(s);
  SimulationOptions o = options(Integrator::euler, 0.01, 10.0);
  o.converged_below = 1e-6;
  const auto all = simulate_homing(prepared.problem, prepared.agents, o, 1);
  EXPECT_EQ(all.status, RunStatus::converged);
  // Agent 1 alone gives the same result as inside the group.
  std::vector<HomingAgent> single{prepared.agents[1]};
  const auto alone = simulate_homing(prepared.problem, single, o, 1);
  // Different noise stream index, but no noise: identical.
  EXPECT_EQ(alone.agents[0].steps, all.agents[1].steps);
  EXPECT_EIGEN_NEAR(alone.agents[0].final_position, all.agents[1].final_position, 0.0);
  EXPECT_LT(all.agents[0].steps, all.agents[2].steps);  // closer start stops earlier
  EXPECT_EQ(all.steps, all.agents[2].steps);
}

TEST(Homing, ThreeDimensionalRotationAboutAnAxis) {
  HomingScenario s;
  s.believed_anchors.resize(3, 4);
  s.believed_anchors << 0, 4, 0, 0, 0, 0, 4, 0, 0, 0, 0, 4;
  const Eigen::Vector3d axis(0, 0, 1);
  s.world_T_anchor = {rotation_3d(axis, 60), Eigen::Vector3d(1, 0, -1)};
  s.gain = -2 * Eigen::MatrixXd::Identity(3, 3);
  s.starts = Eigen::Vector3d(2, 2, 2);
  s.targets = Eigen::Vector3d(1, 0, 0);
  const auto prepared = prepare_homing(s);
  EXPECT_TRUE(prepared.prediction.stable);
  EXPECT_EIGEN_NEAR(
      prepared.agents[0].equilibrium,
      Eigen::VectorXd(rotation_3d(axis, 60) * Eigen::Vector3d(1, 0, 0) + Eigen::Vector3d(1, 0, -1)), 1e-12);
  // 120° about z: the in-plane pair has real part -2 cos(120°) > 0.
  s.world_T_anchor.linear = rotation_3d(axis, 120);
  EXPECT_FALSE(prepare_homing(s).prediction.stable);
}
