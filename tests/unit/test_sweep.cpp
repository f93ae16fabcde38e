// Sweeps: deterministic for any thread count, and matching the homing prediction.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "dcoupling/studies/parallel.hpp"
#include "dcoupling/studies/sweep.hpp"

using namespace dcoupling;

namespace {

HomingScenario four_anchor_homing(double noise) {
  HomingScenario s;
  s.believed_anchors.resize(2, 4);
  s.believed_anchors << -5, 5, 0, 4, -5, -5, 5, 4;
  s.world_T_anchor = AffineTransform::identity(2);
  s.gain = -5 * Eigen::MatrixXd::Identity(2, 2);
  s.starts = Eigen::Vector2d(2, 1);
  s.targets = Eigen::Vector2d(0, 0);
  s.noise = NoiseModel::uniform(noise);
  return s;
}

SimulationOptions sweep_options() {
  SimulationOptions o;
  o.dt = 0.01;
  o.duration = 30;
  o.converged_below = 0.05;
  o.diverged_above = 1e4;
  return o;
}

std::vector<SweepCell> homing_sweep(int threads, const std::vector<double>& perturbations = {}) {
  const HomingScenario s = four_anchor_homing(0.2);
  const SimulationOptions o = sweep_options();
  SweepSpec spec;
  spec.rotations_deg = inclusive_range(-360, 360, 10);
  spec.perturbations = perturbations;
  spec.trials = 8;
  spec.threads = threads;
  spec.seed = 99;
  return run_sweep(
      spec, [&](const SweepPoint& p, std::uint64_t seed) { return homing_trial(s, o, p, false, seed); },
      [&](const SweepPoint& p) { return homing_sweep_prediction(s, p, false); });
}

bool same_counts(const std::vector<SweepCell>& a, const std::vector<SweepCell>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].converged != b[i].converged || a[i].diverged != b[i].diverged ||
        a[i].undecided != b[i].undecided)
      return false;
  return true;
}

}  // namespace

TEST(Parallel, EveryIndexRunsExactlyOnceAndErrorsPropagate) {
  std::vector<int> hits(1000, 0);
  parallel_for(hits.size(), 3, [&](std::size_t i, int) { ++hits[i]; });
  for (int h : hits) ASSERT_EQ(h, 1);
  EXPECT_THROW(parallel_for(100, 2,
                            [](std::size_t i, int) {
                              if (i == 37) throw std::runtime_error("trial 37");
                            }),
               std::runtime_error);
}

TEST(Sweep, InclusiveRangeIncludesBothEndsAndRejectsBadSteps) {
  EXPECT_EQ(inclusive_range(-360, 360, 90).size(), 9u);
  EXPECT_DOUBLE_EQ(inclusive_range(0, 1, 0.1).back(), 1.0);
  EXPECT_EQ(inclusive_range(5, 5, 1).size(), 1u);
  EXPECT_THROW(inclusive_range(0, 1, 0), std::invalid_argument);
  EXPECT_THROW(inclusive_range(0, 1, -0.5), std::invalid_argument);
  EXPECT_THROW(inclusive_range(0, 1e9, 1e-3), std::invalid_argument);
}

TEST(Sweep, CountsAreIdenticalForOneAndThreeThreads) {
  const auto one = homing_sweep(1), three = homing_sweep(3);
  EXPECT_TRUE(same_counts(one, three));
  // Noise makes trials differ, but the seed fixes them.
  EXPECT_TRUE(same_counts(homing_sweep(2), one));
}

// Away from the boundary (|cos theta| > 0.05) every trial does what the prediction says.
TEST(Sweep, HomingRegionOfAttractionMatchesThePredictionAwayFromTheBoundary) {
  const auto cells = homing_sweep(2);
  ASSERT_EQ(cells.size(), 73u);
  int checked = 0;
  for (const auto& c : cells) {
    const double cos_theta = std::cos(c.point.rotation_deg * std::numbers::pi / 180);
    if (std::abs(cos_theta) <= 0.05) continue;
    ++checked;
    EXPECT_EQ(c.predicted_stable, cos_theta > 0) << c.point.rotation_deg;
    if (cos_theta > 0)
      EXPECT_EQ(c.converged, c.trials) << "theta " << c.point.rotation_deg;
    else
      EXPECT_EQ(c.diverged, c.trials) << "theta " << c.point.rotation_deg;
  }
  EXPECT_EQ(checked, 69);
}

TEST(Sweep, PerturbationAxisMovesStartsAndKeepsDeterminism) {
  const auto a = homing_sweep(1, {0.0, 3.0}), b = homing_sweep(2, {0.0, 3.0});
  ASSERT_EQ(a.size(), 146u);
  EXPECT_TRUE(same_counts(a, b));
  EXPECT_EQ(a[1].point.perturbation, 3.0);
}
