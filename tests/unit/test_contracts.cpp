// Contracts that mutation checks found untested: the estimate recorded under RK4 is the
// first stage's, homing agent k's noise is Rng(seed, {k}), the generators match their
// published reference algorithms, and exact-distance estimates stay at rounding level for
// ill-conditioned anchors (orthogonal factorisation, not the normal equations).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <limits>

#include "dcoupling/core/random.hpp"
#include "dcoupling/estimation/distance_coupled_estimator.hpp"
#include "dcoupling/geometry/transform.hpp"
#include "dcoupling/localization/range_localizer.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/homing_scenario.hpp"
#include "eigen_testing.hpp"
#include "formation_law_fixtures.hpp"

using namespace dcoupling;

namespace {

// SplitMix64 as Vigna's splitmix64.c defines it.
struct ReferenceSplitMix64 {
  std::uint64_t x;
  std::uint64_t next() {
    std::uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
};

// xoshiro256** 1.0 as Blackman and Vigna's xoshiro256starstar.c defines it.
struct ReferenceXoshiro256StarStar {
  std::uint64_t s[4];
  static std::uint64_t rotl(const std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t next() {
    const std::uint64_t result = rotl(s[1] * 5, 7) * 9;
    const std::uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
  }
};

struct Recorder : HomingObserver {
  std::vector<Eigen::VectorXd> positions, estimates;
  void on_sample(double, int, const Eigen::VectorXd& x, const Eigen::VectorXd& e, double) override {
    positions.push_back(x);
    estimates.push_back(e);
  }
};

}  // namespace

TEST(RandomKnownAnswers, SplitMix64MatchesTheReferenceAndItsPublishedFirstOutputs) {
  // splitmix64.c seeded with 0.
  std::uint64_t state = 0;
  EXPECT_EQ(splitmix64(state), 0xe220a8397b1dcdafULL);
  EXPECT_EQ(splitmix64(state), 0x6e789e6aa1b965f4ULL);
  EXPECT_EQ(splitmix64(state), 0x06c45d188009454fULL);
  EXPECT_EQ(splitmix64(state), 0xf88bb8a8724c81ecULL);
  for (std::uint64_t seed : {0ULL, 1ULL, 42ULL, 0xdeadbeefULL, ~0ULL}) {
    ReferenceSplitMix64 reference{seed};
    std::uint64_t s = seed;
    for (int i = 0; i < 1000; ++i)
      ASSERT_EQ(splitmix64(s), reference.next()) << "seed " << seed << " output " << i;
  }
}

TEST(RandomKnownAnswers, Xoshiro256StarStarMatchesTheReferenceStep) {
  // Rng(seed) with no streams fills its state with four SplitMix64 outputs from `seed`.
  for (std::uint64_t seed : {0ULL, 1ULL, 7ULL, 0x123456789abcdefULL}) {
    ReferenceSplitMix64 sm{seed};
    ReferenceXoshiro256StarStar reference{{sm.next(), sm.next(), sm.next(), sm.next()}};
    Rng rng(seed);
    for (int i = 0; i < 10000; ++i)
      ASSERT_EQ(rng.next(), reference.next()) << "seed " << seed << " output " << i;
  }
  // Derived here from the reference definitions above (seed 0): a changed generator fails
  // even if the transcription above were changed with it.
  Rng rng(0);
  EXPECT_EQ(rng.next(), 0x99ec5f36cb75f2b4ULL);
  EXPECT_EQ(rng.next(), 0xbf6e1f784956452aULL);
  EXPECT_EQ(rng.next(), 0x1a5f849d4933e6e0ULL);
  // uniform01 keeps the top 53 bits.
  Rng a(5), b(5);
  EXPECT_EQ(a.uniform01(), static_cast<double>(b.next() >> 11) * 0x1.0p-53);
}

TEST(HomingContract, RecordedEstimateUnderRk4IsTheFirstStage) {
  HomingScenario s;
  s.believed_anchors = (Eigen::MatrixXd(2, 3) << -5, 5, 0, -5, -5, 5).finished();
  s.world_T_anchor = AffineTransform::identity(2);  // exact anchors: the estimate is the position
  s.gain = -5 * Eigen::MatrixXd::Identity(2, 2);
  s.starts = Eigen::Vector2d(3, -2);
  s.targets = Eigen::Vector2d(0, 0);
  const PreparedHoming prepared = prepare_homing(s);
  SimulationOptions o;
  o.integrator = Integrator::rk4;
  o.dt = 0.05;
  o.duration = 1.0;
  o.converged_below = 0.0;
  Recorder recorder;
  simulate_homing(prepared.problem, prepared.agents, o, 1, &recorder);
  ASSERT_GT(recorder.positions.size(), 10u);
  for (std::size_t i = 0; i < recorder.positions.size(); ++i)
    EXPECT_EIGEN_NEAR(recorder.estimates[i], recorder.positions[i], 1e-12) << "sample " << i;
}

TEST(FormationContract, RecordedEstimateUnderRk4IsTheFirstStage) {
  FormationScenario s;
  s.formation = (Eigen::MatrixXd(2, 5) << 0, 30, 40, 15, -10, 0, 0, 25, 40, 25).finished();
  s.law = DistanceCoupledParameters{-5 * Eigen::MatrixXd::Identity(2, 2)};
  s.start.perturbation = 5.0;
  const FormationProblem problem = prepare_formation(s);
  const auto& law = std::get<DistanceCoupledFormation>(problem.controller);
  SimulationOptions o;
  o.integrator = Integrator::rk4;
  o.dt = 0.05;
  o.duration = 1.0;
  o.converged_below = 0.0;
  struct Samples : FormationObserver {
    std::vector<Eigen::MatrixXd> positions, estimates;
    void on_sample(double, const Eigen::MatrixXd& x, const Eigen::MatrixXd* e, double) override {
      positions.push_back(x);
      estimates.push_back(*e);
    }
  } samples;
  for (bool fast : {true, false}) {
    FormationProblem p = problem;
    if (!fast) p.noise = dcoupling::testing::exact_ranges_measured_per_agent();
    samples.positions.clear(), samples.estimates.clear();
    simulate_formation(p, formation_start(s, 3), o, 3, &samples);
    ASSERT_GT(samples.positions.size(), 10u);
    FormationWorkspace ws(2, 5);
    Eigen::MatrixXd oracle(2, 5);
    // The last sample is the final state (its estimate is computed there too).
    for (std::size_t i = 0; i < samples.positions.size(); ++i) {
      law.estimate_exact(samples.positions[i], ws, oracle);
      EXPECT_EIGEN_NEAR(samples.estimates[i], oracle, 1e-9) << "sample " << i << " fast " << fast;
    }
  }
}

// Oracle: agent k's Euler steps written out by hand with its noise drawn from Rng(seed, {k}),
// anchor by anchor.
TEST(HomingContract, AgentKsNoiseStreamIsRngSeedK) {
  HomingScenario s;
  s.believed_anchors = (Eigen::MatrixXd(2, 4) << -5, 5, 0, 4, -5, -5, 5, 4).finished();
  s.world_T_anchor = {rotation_2d(20), Eigen::Vector2d(0.5, -0.3)};
  s.gain = -5 * Eigen::MatrixXd::Identity(2, 2);
  s.starts = (Eigen::MatrixXd(2, 3) << 1, -2, 3, 2, 0, -1).finished();
  s.targets = Eigen::MatrixXd::Zero(2, 3);
  s.noise = NoiseModel::uniform(0.5);
  const PreparedHoming prepared = prepare_homing(s);
  SimulationOptions o;
  o.dt = 0.01;
  o.duration = 0.5;
  o.converged_below = 0.0;
  const std::uint64_t seed = 77;
  const HomingResult result = simulate_homing(prepared.problem, prepared.agents, o, seed);
  for (std::uint64_t k = 0; k < 3; ++k) {
    Rng rng(seed, {k});
    Eigen::VectorXd x = s.starts.col(static_cast<Eigen::Index>(k));
    const Eigen::MatrixXd a = s.world_T_anchor.apply(s.believed_anchors);
    for (std::int64_t step = 0; step < o.step_count(); ++step) {
      Eigen::VectorXd d(4);
      for (int i = 0; i < 4; ++i) d[i] = (x - a.col(i)).norm() + rng.uniform(-0.5, 0.5);
      x += o.dt * (s.gain * prepared.problem.estimator.estimate(d));
    }
    EXPECT_EIGEN_NEAR(result.agents[k].final_position, x, 1e-12) << "agent " << k;
  }
}

// Error of the exact-distance estimate against cond(AᵀA) over eight decades: rounding level,
// eps sqrt(cond) times the problem's size, where the normal equations lose eps cond.
TEST(EstimatorConditioning, ExactDistanceErrorStaysAtRoundingLevelUpToTheRefusalThreshold) {
  constexpr double eps = std::numeric_limits<double>::epsilon();
  double worst_ratio = 0.0, normal_at_top = 0.0, bound_at_top = 0.0;
  for (int decade = 4; decade <= 11; ++decade) {
    const double delta = 20.0 * std::pow(10.0, -decade / 2.0);  // cond(S) ~ (extent / delta)^2
    Eigen::MatrixXd flat(2, 4);
    flat << -10, 10, 0, 3, 0, 0, delta, -delta;
    // Turned off the axes: ill-conditioning along a coordinate axis is only a scaling, which
    // the normal equations survive; along a generic direction they do not.
    const Eigen::MatrixXd anchors = Eigen::MatrixXd(rotation_2d(37)) * flat;
    const DistanceCoupledEstimator estimator(anchors);
    const double cond = estimator.gram_condition_number();
    ASSERT_GT(cond, std::pow(10.0, decade - 1.0));
    ASSERT_LT(cond, std::pow(10.0, decade + 1.5));
    EXPECT_EQ(estimator.ill_conditioned(), cond > 1e8);
    // The normal equations, -1/2 S^{-1} sum (a_i - ā) g_i with S formed (the old weights).
    const Eigen::VectorXd centroid = anchors.rowwise().mean();
    const Eigen::MatrixXd M = anchors.colwise() - centroid;
    const Eigen::MatrixXd normal_weights = -0.5 * (M * M.transpose()).ldlt().solve(M);
    for (int trial = 0; trial < 20; ++trial) {
      Rng rng(805, {static_cast<std::uint64_t>(decade), static_cast<std::uint64_t>(trial)});
      const Eigen::Vector2d x(rng.uniform(-8, 8), rng.uniform(-8, 8));
      const Eigen::VectorXd d = dcoupling::testing::exact_distances(anchors, x);
      const double error = (estimator.estimate(d) - x).norm();
      const double bound = eps * std::sqrt(cond) * 20.0;
      worst_ratio = std::max(worst_ratio, error / bound);
      if (decade == 11) {
        const Eigen::VectorXd g = d.array().square().matrix() - anchors.colwise().squaredNorm().transpose();
        normal_at_top = std::max(normal_at_top, (normal_weights * g - x).norm());
        bound_at_top = bound;
      }
    }
  }
  EXPECT_LT(worst_ratio, 10.0);
  // The test can tell the two apart: the normal equations are far beyond the bound at the top.
  EXPECT_GT(normal_at_top, 10.0 * bound_at_top) << normal_at_top << " vs " << bound_at_top;
}

// The weighted refinement's optimum itself: the gradient of sum_i (r_i - |x - a_i|)^2 / sigma_i^2
// vanishes there (and that of the 1/sigma-weighted cost does not).
TEST(LocalizerContract, WeightedRefinementReachesTheInverseVarianceOptimum) {
  for (int trial = 0; trial < 20; ++trial) {
    Rng rng(806, {static_cast<std::uint64_t>(trial)});
    Eigen::MatrixXd anchors(2, 6);
    for (int i = 0; i < 6; ++i) {
      const double angle = 2 * 3.14159265358979 * i / 6 + rng.uniform(-0.3, 0.3);
      anchors.col(i) = rng.uniform(6, 10) * Eigen::Vector2d(std::cos(angle), std::sin(angle));
    }
    const Eigen::Vector2d truth(rng.uniform(-3, 3), rng.uniform(-3, 3));
    LocalizerOptions options;
    options.refine = true;
    options.robust = false;        // every range takes part: the optimum over all of them
    options.max_iterations = 500;  // Gauss-Newton converges linearly when the residuals are not small
    std::vector<RangeMeasurement> m;
    for (int i = 0; i < 6; ++i) {
      options.range_sigma.push_back(rng.uniform(0.05, 2.0));
      m.push_back({i, (truth - anchors.col(i)).norm() + rng.uniform(-0.4, 0.4)});
    }
    RangeLocalizer localizer(anchors, options);
    const LocateResult r = localizer.locate(m);
    ASSERT_EQ(r.refine_status, RefineStatus::converged) << "trial " << trial;
    const Eigen::Vector2d x = r.refined;
    const auto gradient = [&](double power) {
      Eigen::Vector2d g = Eigen::Vector2d::Zero();
      double scale = 0;
      for (int i = 0; i < 6; ++i) {
        const Eigen::Vector2d e = x - anchors.col(i);
        const double w = 1.0 / std::pow(options.range_sigma[static_cast<std::size_t>(i)], power);
        g += -2.0 * w * (m[static_cast<std::size_t>(i)].range - e.norm()) * e / e.norm();
        scale = std::max(scale, w);
      }
      return g.norm() / scale;
    };
    EXPECT_LT(gradient(2), 1e-7) << "trial " << trial;  // the cost is flat to rounding within this
    EXPECT_GT(gradient(1), 1e-4) << "trial " << trial;
  }
}

// Fewer pairs than coordinates cannot fix a position: refused, whatever the factorisation.
TEST(EstimatorConditioning, TooFewPairsAreRankDeficient) {
  const Eigen::MatrixXd anchors = (Eigen::MatrixXd(2, 3) << -5, 5, 0, -5, -5, 5).finished();
  EXPECT_THROW(DistanceCoupledEstimator(anchors, PairSet::from_list({{0, 1}})), std::invalid_argument);
  EXPECT_NO_THROW(DistanceCoupledEstimator(anchors, PairSet::from_list({{0, 1}, {1, 2}})));
}
