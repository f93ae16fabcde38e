// Sweeps: deterministic for any thread count, and matching the homing prediction.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <mutex>
#include <numbers>
#include <set>
#include <vector>

#include "dcoupling/core/random.hpp"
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

// The seeds run_sweep hands the trial function, sorted, per grid point (rotation index,
// perturbation index, key indices).
using PointIndex = std::array<int, 4>;
std::map<PointIndex, std::vector<std::uint64_t>> trial_seeds(SweepSpec spec) {
  spec.threads = 2;
  std::mutex mutex;
  std::map<PointIndex, std::vector<std::uint64_t>> seeds;
  run_sweep(
      spec,
      [&](const SweepPoint& p, std::uint64_t seed) {
        const std::lock_guard lock(mutex);
        seeds[{p.rotation_index, p.perturbation_index, p.key_index[0], p.key_index[1]}].push_back(seed);
        return RunStatus::converged;
      },
      [](const SweepPoint&) { return Verdict::stable; });
  for (auto& [point, list] : seeds) std::sort(list.begin(), list.end());
  return seeds;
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

// The seed of trial t at rotation i, perturbation j is derive_seed(seed, {i, j, t})
// (sweep.hpp): a different stream along each grid axis, for each trial and each base seed.
TEST(Sweep, TrialSeedDiffersAlongEachGridAxisAndAcrossTrials) {
  SweepSpec spec;
  spec.rotations_deg = {0, 10, 20};
  spec.perturbations = {0.0, 0.5, 1.0, 1.5};
  spec.trials = 5;
  spec.seed = 11;
  const auto seeds = trial_seeds(spec);
  ASSERT_EQ(seeds.size(), 12u);
  std::set<std::uint64_t> distinct;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) {
      std::vector<std::uint64_t> expected;
      for (std::uint64_t t = 0; t < 5; ++t)
        expected.push_back(
            derive_seed(11, {static_cast<std::uint64_t>(i), static_cast<std::uint64_t>(j), t}));
      std::sort(expected.begin(), expected.end());
      EXPECT_EQ(seeds.at({i, j, 0, 0}), expected) << "rotation " << i << ", perturbation " << j;
      distinct.insert(expected.begin(), expected.end());
    }
  EXPECT_EQ(distinct.size(), 60u) << "one stream per (rotation, perturbation, trial)";
  spec.seed = 12;
  for (const auto& [point, list] : trial_seeds(spec))
    for (std::uint64_t s : list) EXPECT_EQ(distinct.count(s), 0u) << "base seed 12 repeats a seed of 11";
}

// --vary axes do not enter the seed (common random numbers): every key value of a point sees
// the seeds of the sweep without that axis, on a key x perturbation, a rotation x key and a
// key x key grid.
TEST(Sweep, TrialSeedDoesNotDependOnVaryAxes) {
  SweepSpec plain;
  plain.perturbations = {0.0, 1.0, 2.0};
  plain.trials = 4;
  plain.seed = 5;
  SweepSpec keyed = plain;
  keyed.keys = {{"noise.magnitude", {0.0, 0.5, 1.0}}};
  const auto without = trial_seeds(plain), with = trial_seeds(keyed);
  ASSERT_EQ(without.size(), 3u);
  ASSERT_EQ(with.size(), 9u);
  for (int j = 0; j < 3; ++j) {
    const auto& own = without.at({0, j, 0, 0});
    if (j > 0) {
      EXPECT_NE(own, without.at({0, j - 1, 0, 0})) << "perturbation " << j;
    }
    for (int k = 0; k < 3; ++k)
      EXPECT_EQ(with.at({0, j, k, 0}), own) << "perturbation " << j << ", key " << k;
  }

  SweepSpec rotations;
  rotations.rotations_deg = {-30, 0, 30, 60};
  rotations.trials = 3;
  SweepSpec rotations_keyed = rotations;
  rotations_keyed.keys = {{"controller.gain", {1.0, 2.0}}};
  const auto by_rotation = trial_seeds(rotations), by_rotation_keyed = trial_seeds(rotations_keyed);
  ASSERT_EQ(by_rotation_keyed.size(), 8u);
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 2; ++k)
      EXPECT_EQ(by_rotation_keyed.at({i, 0, k, 0}), by_rotation.at({i, 0, 0, 0})) << "rotation " << i;

  SweepSpec none;
  none.trials = 6;
  SweepSpec two_keys = none;
  two_keys.keys = {{"noise.magnitude", {0.1, 0.2}}, {"controller.gain", {1.0, 2.0, 3.0}}};
  const auto single = trial_seeds(none), grid = trial_seeds(two_keys);
  ASSERT_EQ(single.size(), 1u);
  ASSERT_EQ(grid.size(), 6u);
  EXPECT_EQ(std::set<std::uint64_t>(single.begin()->second.begin(), single.begin()->second.end()).size(), 6u)
      << "six trials, six seeds";
  for (const auto& [point, list] : grid) EXPECT_EQ(list, single.at({0, 0, 0, 0}));
}
