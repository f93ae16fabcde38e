// Range dropouts and NLOS outliers (what real ranging does to the estimate): the restricted-subset estimate
// against a literal K (h - b) built from the arrived anchors alone, the hold on too few ranges, the draws'
// statistics, the gradient law's dropped edges, and a homing loop against a literal loop written here.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <vector>

#include "dcoupling/control/gradient_formation.hpp"
#include "dcoupling/estimation/range_subset_estimator.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/formation_simulation.hpp"
#include "dcoupling/sim/homing_scenario.hpp"
#include "dcoupling/sim/measurement.hpp"
#include "eigen_testing.hpp"
#include "formation_law_fixtures.hpp"

using namespace dcoupling;
using dcoupling::testing::random_matrix;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// eq:policy_components and eq:distance-coupled_position as written, over the pairs of
// `pairs` whose two anchors both arrived: A rows -2 (a_i - a_j)^T, b = |a_i|^2 - |a_j|^2,
// h = d_i^2 - d_j^2, x = (A^T A)^{-1} A^T (h - b).
Eigen::VectorXd literal_restricted(const Eigen::MatrixXd& anchors,
                                   const std::vector<std::pair<int, int>>& pairs, const Eigen::VectorXd& d) {
  std::vector<std::pair<int, int>> kept;
  for (const auto& [i, j] : pairs)
    if (!std::isnan(d[i]) && !std::isnan(d[j])) kept.emplace_back(i, j);
  Eigen::MatrixXd A(static_cast<Eigen::Index>(kept.size()), anchors.rows());
  Eigen::VectorXd hb(static_cast<Eigen::Index>(kept.size()));
  for (std::size_t r = 0; r < kept.size(); ++r) {
    const auto [i, j] = kept[r];
    const auto row = static_cast<Eigen::Index>(r);
    A.row(row) = -2.0 * (anchors.col(i) - anchors.col(j)).transpose();
    hb[row] = d[i] * d[i] - d[j] * d[j] - (anchors.col(i).squaredNorm() - anchors.col(j).squaredNorm());
  }
  return (A.transpose() * A).inverse() * (A.transpose() * hb);
}

std::vector<std::pair<int, int>> all_pairs(int p) {
  std::vector<std::pair<int, int>> out;
  for (int i = 0; i < p; ++i)
    for (int j = i + 1; j < p; ++j) out.emplace_back(i, j);
  return out;
}

}  // namespace

// Both paths (tabulated at p <= 8, downdated beyond), three pair sets, 2-D and 3-D: every
// estimate from a random subset equals the literal estimator on that subset.
TEST(RangeSubsetEstimator, MatchesALiteralEstimatorOnTheArrivedAnchors) {
  Rng cases(14, {1});
  int compared = 0;
  for (int n : {2, 3}) {
    for (int p : {n + 2, 7, 14}) {
      const Eigen::MatrixXd anchors = random_matrix(cases, n, p, 10.0);
      std::vector<std::pair<int, int>> list;
      for (int i = 0; i + 1 < p; ++i) list.emplace_back(i, i + 1);
      for (int i = 0; i + 2 < p; ++i) list.emplace_back(i, i + 2);
      for (const PairSet& set : {PairSet::all_pairs(), PairSet::reference_to(1), PairSet::from_list(list)}) {
        const DistanceCoupledEstimator full(anchors, set);
        const RangeSubsetEstimator subsets(full);
        EXPECT_EQ(subsets.cached(), p <= RangeSubsetEstimator::kMaxCachedAnchors);
        RangeSubsetWorkspace ws(n, p);
        for (int trial = 0; trial < 30; ++trial) {
          const Eigen::VectorXd x = random_matrix(cases, n, 1, 8.0);
          Eigen::VectorXd d(p);
          for (int i = 0; i < p; ++i) d[i] = (x - anchors.col(i)).norm() + cases.uniform(-0.3, 0.3);
          int arrived = p;
          for (int i = 0; i < p && arrived > n + 1; ++i)
            if (cases.uniform01() < 0.35) {
              d[i] = kNaN;
              --arrived;
            }
          // The oracle needs a full-rank restricted A; skip subsets that lose it (tested below).
          const Eigen::VectorXd expected = literal_restricted(anchors, full.pairs(), d);
          std::vector<std::pair<int, int>> kept;
          for (const auto& [i, j] : full.pairs())
            if (!std::isnan(d[i]) && !std::isnan(d[j])) kept.emplace_back(i, j);
          Eigen::MatrixXd B(static_cast<Eigen::Index>(kept.size()), n);
          for (std::size_t r = 0; r < kept.size(); ++r)
            B.row(static_cast<Eigen::Index>(r)) =
                (anchors.col(kept[r].first) - anchors.col(kept[r].second)).transpose();
          if (kept.size() < static_cast<std::size_t>(n) ||
              Eigen::JacobiSVD<Eigen::MatrixXd>(B).singularValues().minCoeff() < 1e-3)
            continue;
          Eigen::VectorXd got = Eigen::VectorXd::Constant(n, 123.0);
          ASSERT_TRUE(subsets.estimate(d, ws, got)) << "n=" << n << " p=" << p << " " << set.describe();
          EXPECT_EIGEN_NEAR(got, expected, 1e-9)
              << "n=" << n << " p=" << p << " " << set.describe() << " trial " << trial;
          // The missing ranges as a list, their entries NaN or any number (a measurement told
          // not to mark them): the same estimate.
          std::vector<int> missing;
          Eigen::VectorXd unmarked = d;
          for (int i = 0; i < p; ++i)
            if (std::isnan(d[i])) {
              missing.push_back(i);
              unmarked[i] = cases.uniform(0.0, 30.0);
            }
          for (const Eigen::VectorXd* input : {&d, &unmarked}) {
            Eigen::VectorXd listed = Eigen::VectorXd::Constant(n, 123.0);
            ASSERT_TRUE(subsets.estimate(*input, missing, ws, listed));
            EXPECT_EIGEN_NEAR(listed, expected, 1e-9)
                << "n=" << n << " p=" << p << " " << set.describe() << (input == &d ? " NaN" : " unmarked")
                << " trial " << trial;
          }
          ++compared;
        }
      }
    }
  }
  EXPECT_GT(compared, 400);
}

TEST(RangeSubsetEstimator, EveryRangePresentIsTheFullEstimateBitForBit) {
  Rng cases(14, {2});
  for (int p : {4, 20}) {
    const Eigen::MatrixXd anchors = random_matrix(cases, 2, p, 10.0);
    const DistanceCoupledEstimator full(anchors);
    const RangeSubsetEstimator subsets(full);
    RangeSubsetWorkspace ws(2, p);
    const Eigen::VectorXd d = random_matrix(cases, p, 1, 5.0).cwiseAbs();
    Eigen::VectorXd got(2), expected(2);
    ASSERT_TRUE(subsets.estimate(d, ws, got));
    full.estimate(d, expected);
    for (int j = 0; j < 2; ++j)
      EXPECT_EQ(std::bit_cast<std::uint64_t>(got[j]), std::bit_cast<std::uint64_t>(expected[j]));
  }
}

// Fewer than n + 1 ranges, or arrived anchors on one line: no estimate, the output untouched.
TEST(RangeSubsetEstimator, TooFewOrCollinearArrivedAnchorsGiveNoEstimate) {
  for (int p : {5, 12}) {  // tabulated and downdated
    Eigen::MatrixXd anchors(2, p);
    for (int i = 0; i < p; ++i) anchors.col(i) << i, (i < 3 ? 0.0 : i * i);  // anchors 0, 1, 2 on the x axis
    const DistanceCoupledEstimator full(anchors);
    const RangeSubsetEstimator subsets(full);
    RangeSubsetWorkspace ws(2, p);
    const Eigen::Vector2d held(7.0, -3.0);
    Eigen::VectorXd out = held;

    Eigen::VectorXd two = Eigen::VectorXd::Constant(p, kNaN);
    two[3] = 4.0;
    two[4] = 5.0;  // n = 2 ranges: fewer than n + 1
    EXPECT_FALSE(subsets.estimate(two, ws, out)) << p;
    EXPECT_EQ(out, held);

    Eigen::VectorXd collinear = Eigen::VectorXd::Constant(p, kNaN);
    collinear.head(3) << 1.0, 2.0, 3.0;
    EXPECT_FALSE(subsets.estimate(collinear, ws, out)) << p;
    EXPECT_EQ(out, held);

    Eigen::VectorXd three = collinear;
    three[3] = 9.0;  // adds an anchor off the line: now it spans
    EXPECT_TRUE(subsets.estimate(three, ws, out)) << p;
    EXPECT_NE(out, held);
  }
}

// The reference pair set: losing the reference anchor loses every pair.
TEST(RangeSubsetEstimator, LosingTheReferenceAnchorLeavesNoPairs) {
  Rng cases(14, {3});
  for (int p : {5, 11}) {
    const DistanceCoupledEstimator full(random_matrix(cases, 2, p, 10.0), PairSet::reference_to(0));
    const RangeSubsetEstimator subsets(full);
    RangeSubsetWorkspace ws(2, p);
    Eigen::VectorXd d = Eigen::VectorXd::Constant(p, 3.0);
    d[0] = kNaN;
    Eigen::VectorXd out = Eigen::VectorXd::Zero(2);
    EXPECT_FALSE(subsets.estimate(d, ws, out)) << p;
  }
}

// Faults draw nothing when off: the stream is today's (d = |x - a| + noise, one draw each).
TEST(RangeFaults, OffKeepsTheRandomStream) {
  Eigen::MatrixXd anchors(2, 4);
  anchors << 0, 10, 0, 7, 0, 0, 10, 7;
  const Eigen::Vector2d x(2.0, 3.0);
  NoiseModel noise = NoiseModel::uniform(0.2);
  Rng rng(5), oracle(5);
  Eigen::VectorXd d(4);
  for (int sample = 0; sample < 50; ++sample) {
    measure_distances(anchors, x, noise, rng, d);
    for (int i = 0; i < 4; ++i) {
      const double expected = (x - anchors.col(i)).norm() + oracle.uniform(-0.2, 0.2);
      EXPECT_EQ(std::bit_cast<std::uint64_t>(d[i]), std::bit_cast<std::uint64_t>(expected));
    }
  }
}

// Over seeded draws: the dropout frequency and the outliers' frequency, range and mean, each
// within about 5 standard deviations (a wrong probability or interval fails them).
TEST(RangeFaults, DropoutAndOutlierStatistics) {
  Eigen::MatrixXd anchors(2, 4);
  anchors << 0, 10, 0, 7, 0, 0, 10, 7;
  const Eigen::Vector2d x(2.0, 3.0);
  NoiseModel noise = NoiseModel::exact();
  noise.dropout = 0.1;
  noise.outlier_probability = 0.2;
  noise.outlier_low = 0.5;
  noise.outlier_high = 3.0;
  Rng rng(14, {4});
  Eigen::VectorXd d(4);
  const int samples = 25000, ranges = 4 * samples;
  int dropped = 0, outliers = 0, below_one = 0;
  double excess_sum = 0.0, smallest = 1e9, largest = -1e9;
  for (int s = 0; s < samples; ++s) {
    measure_distances(anchors, x, noise, rng, d);
    for (int i = 0; i < 4; ++i) {
      if (std::isnan(d[i])) {
        ++dropped;
        continue;
      }
      const double excess = d[i] - (x - anchors.col(i)).norm();
      if (std::abs(excess) < 1e-12) continue;
      ++outliers;
      excess_sum += excess;
      smallest = std::min(smallest, excess);
      largest = std::max(largest, excess);
      if (excess < 1.0) ++below_one;
    }
  }
  const double drop_rate = static_cast<double>(dropped) / ranges;
  EXPECT_NEAR(drop_rate, 0.1, 5 * std::sqrt(0.1 * 0.9 / ranges));
  // Outliers are decided before the dropout, so among the arrived ranges their rate is p.
  const double arrived = ranges - dropped;
  EXPECT_NEAR(outliers / arrived, 0.2, 5 * std::sqrt(0.2 * 0.8 / arrived));
  EXPECT_GE(smallest, 0.5);
  EXPECT_LT(largest, 3.0);
  EXPECT_GT(largest, 2.95);
  EXPECT_LT(smallest, 0.55);
  // U[0.5, 3]: mean 1.75, sd 2.5 / sqrt(12); P(excess < 1) = 0.2.
  EXPECT_NEAR(excess_sum / outliers, 1.75, 5 * (2.5 / std::sqrt(12.0)) / std::sqrt(outliers));
  EXPECT_NEAR(static_cast<double>(below_one) / outliers, 0.2, 5 * std::sqrt(0.2 * 0.8 / outliers));
}

// The geometric draws over one agent's 40 ranges: every position (first and last included,
// the agent's own skipped) is lost with probability p, adjacent positions independently
// (both lost: p^2; a loss after a loss: p), the lost list is exactly the NaN entries in
// ascending order, and an unmarked measurement draws the same losses, its entries finite.
TEST(RangeFaults, DropoutsAreIndependentWithRateP) {
  Rng cases(14, {8});
  const int m = 41, agent = 17;
  const Eigen::MatrixXd X = random_matrix(cases, 2, m, 5.0);
  for (double p : {0.1, 0.6}) {
    NoiseModel noise = NoiseModel::uniform(0.01);
    noise.dropout = p;
    Rng rng(7, {static_cast<std::uint64_t>(p * 10)}), twin = rng;
    Eigen::VectorXd d(m), unmarked(m);
    std::vector<int> lost(m), twin_lost(m);
    std::vector<long> per_index(m, 0);
    long both = 0, losses_before_last = 0;
    const int samples = 20000;
    for (int s = 0; s < samples; ++s) {
      const Eigen::Index count = measure_agent_distances(X, agent, noise, rng, d, lost.data());
      const Eigen::Index twin_count =
          measure_agent_distances(X, agent, noise, twin, unmarked, twin_lost.data(), /*mark_lost=*/false);
      ASSERT_EQ(count, twin_count);
      ASSERT_TRUE(unmarked.allFinite());
      std::vector<int> nan_at;
      for (int j = 0; j < m; ++j)
        if (std::isnan(d[j])) nan_at.push_back(j);
      ASSERT_EQ(nan_at, std::vector<int>(lost.begin(), lost.begin() + count));
      ASSERT_EQ(nan_at, std::vector<int>(twin_lost.begin(), twin_lost.begin() + count));
      for (const int j : nan_at) ++per_index[static_cast<std::size_t>(j)];
      // Consecutive measured ranges (the agent's own entry is not one): j, next(j).
      for (int j = 0; j + 1 < m; ++j) {
        if (j == agent) continue;
        const int next = j + 1 == agent ? j + 2 : j + 1;
        if (next >= m) continue;
        const bool a = std::isnan(d[j]), b = std::isnan(d[next]);
        both += a && b;
        losses_before_last += a;
      }
    }
    EXPECT_EQ(per_index[static_cast<std::size_t>(agent)], 0);
    const double sd = std::sqrt(p * (1 - p) / samples);
    for (int j = 0; j < m; ++j) {
      if (j == agent) continue;
      EXPECT_NEAR(static_cast<double>(per_index[static_cast<std::size_t>(j)]) / samples, p, 5 * sd)
          << "p=" << p << " index " << j;
    }
    const double pairs = static_cast<double>(samples) * (m - 2);
    EXPECT_NEAR(static_cast<double>(both) / pairs, p * p, 5 * std::sqrt(p * p * (1 - p * p) / pairs)) << p;
    EXPECT_NEAR(static_cast<double>(both) / losses_before_last, p,
                5 * std::sqrt(p * (1 - p) / losses_before_last))
        << p;
  }
}

// The agent's own entry is no measurement: it never drops out and is never an outlier.
TEST(RangeFaults, AgentsOwnEntryStaysZero) {
  Rng cases(14, {5});
  const Eigen::MatrixXd X = random_matrix(cases, 2, 9, 5.0);
  NoiseModel noise = NoiseModel::gaussian(0.1);
  noise.dropout = 0.9;
  noise.outlier_probability = 1.0;
  noise.outlier_low = 1.0;
  noise.outlier_high = 2.0;
  Rng rng(1);
  Eigen::VectorXd d(9);
  for (int rep = 0; rep < 100; ++rep)
    for (Eigen::Index k = 0; k < 9; ++k) {
      measure_agent_distances(X, k, noise, rng, d);
      EXPECT_EQ(d[k], 0.0);
    }
}

// A dropped range leaves its edge's term out of the gradient law: the command equals the law
// on the graph without that edge, written here.
TEST(RangeFaults, GradientLawDropsTheMissingEdgesTerm) {
  Rng cases(14, {6});
  const Eigen::MatrixXd target = random_matrix(cases, 2, 5, 4.0);
  const Eigen::MatrixXd X = random_matrix(cases, 2, 5, 4.0);
  const GradientFormation law(target, 0.7);
  Eigen::VectorXd d(5);
  for (int j = 0; j < 5; ++j) d[j] = (X.col(2) - X.col(j)).norm();
  d[0] = kNaN;
  d[4] = kNaN;
  Eigen::Vector2d u;
  law.agent_command(X, 2, d, u);
  Eigen::Vector2d expected = Eigen::Vector2d::Zero();
  for (int j : {1, 3}) {
    const double star = (target.col(2) - target.col(j)).squaredNorm();
    expected -= 0.7 * ((X.col(2) - X.col(j)).squaredNorm() - star) * (X.col(2) - X.col(j));
  }
  EXPECT_EIGEN_NEAR(u, expected, 1e-12);
}

namespace {

struct SampleRecorder : HomingObserver {
  std::vector<double> t;
  std::vector<Eigen::VectorXd> position, estimate;
  void on_sample(double time, int, const Eigen::VectorXd& p, const Eigen::VectorXd& e, double) override {
    t.push_back(time);
    position.push_back(p);
    estimate.push_back(e);
  }
};

}  // namespace

// A homing agent under Euler with exact ranges and 50% dropouts, against the loop written
// here: the documented draws (geometric gaps between lost ranges), the estimate from the arrived
// anchors (the literal K (h - b) above), and, with fewer than n + 1, the last command held
// (u = 0 before a first estimate).
TEST(RangeFaults, HomingHoldsItsLastCommandWithTooFewRanges) {
  HomingScenario s;
  s.believed_anchors.resize(2, 4);
  s.believed_anchors << -5, 5, 0, 1, -5, -5, 5, 2;
  s.world_T_anchor = {Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero()};
  s.gain = -2.0 * Eigen::MatrixXd::Identity(2, 2);
  s.starts = Eigen::Vector2d(3.0, 4.0);
  s.targets = Eigen::Vector2d(0.5, -1.0);
  s.noise.dropout = 0.5;
  const PreparedHoming prepared = prepare_homing(s);
  SimulationOptions o;
  o.integrator = Integrator::euler;
  o.dt = 0.01;
  o.duration = 1.0;
  o.converged_below = 0.0;
  SampleRecorder rec;
  const std::uint64_t seed = 21;
  simulate_homing(prepared.problem, prepared.agents, o, seed, &rec);
  ASSERT_GE(rec.t.size(), 100u);

  const Eigen::MatrixXd& a = s.believed_anchors;
  Rng rng(seed, {0});
  Eigen::Vector2d x = s.starts.col(0), held = s.targets.col(0);
  int holds = 0, restricted = 0;
  for (std::size_t step = 0; step < 100; ++step) {
    Eigen::VectorXd d(4);
    for (int i = 0; i < 4; ++i) d[i] = (x - a.col(i)).norm();
    int arrived = 4;
    // Geometric skipping: each draw is the number of ranges that arrive before the next lost
    // one. For p = 1/2, P(gap >= g) = 2^-g: with U = (k + 1) 2^-53, gap = floor(-log2 U) =
    // 52 - floor(log2(k + 1)) (k + 1 a power of two, probability 2^-47 here, aside).
    for (int r = -1;;) {
      const std::uint64_t k = rng.next() >> 11;
      const int gap = std::countl_zero(k + 1) - 11;
      if (gap >= 4 - 1 - r) break;
      r += gap + 1;
      d[r] = kNaN;
      --arrived;
    }
    if (arrived >= 3) {
      held = literal_restricted(a, all_pairs(4), d);
      restricted += arrived < 4;
    } else {
      ++holds;
    }
    ASSERT_EIGEN_NEAR(rec.position[step], x, 1e-9) << "step " << step;
    ASSERT_EIGEN_NEAR(rec.estimate[step], held, 1e-9) << "step " << step;
    x += o.dt * (s.gain * (held - s.targets.col(0)));
  }
  EXPECT_GT(holds, 20);  // both branches are exercised
  EXPECT_GT(restricted, 5);
}

// Formation, distance-coupled: each agent's estimate is the literal restricted estimate on its
// arrived ranges, or the column as it was (held) with too few.
TEST(RangeFaults, FormationEstimatesUseEachAgentsArrivedRanges) {
  Rng cases(14, {7});
  for (int m : {6, 11}) {
    const Eigen::MatrixXd target = random_matrix(cases, 2, m, 5.0);
    const DistanceCoupledFormation law(target, -1.0);
    const RangeSubsetEstimator subsets(law.estimator());
    NoiseModel noise = NoiseModel::uniform(0.05);
    noise.dropout = 0.6;
    const Eigen::MatrixXd X = target + random_matrix(cases, 2, m, 0.5);
    std::vector<Rng> rngs, oracle_rngs;
    for (int k = 0; k < m; ++k)
      rngs.emplace_back(3, std::initializer_list<std::uint64_t>{static_cast<std::uint64_t>(k)});
    oracle_rngs = rngs;
    FormationWorkspace fws(2, m);
    RangeSubsetWorkspace sws(2, m);
    const Eigen::MatrixXd before = Eigen::MatrixXd::Constant(2, m, 42.0);
    Eigen::MatrixXd estimates = before;
    measured_formation_estimates(law.formation_estimator(), subsets, X, noise, rngs.data(), fws, sws,
                                 estimates);
    int held = 0, estimated = 0;
    for (int k = 0; k < m; ++k) {
      Eigen::VectorXd d(m);
      measure_agent_distances(X, k, noise, oracle_rngs[static_cast<std::size_t>(k)], d);
      int arrived = 0;
      for (int j = 0; j < m; ++j) arrived += !std::isnan(d[j]);
      if (arrived < 3) {
        EXPECT_EQ(estimates.col(k), before.col(k)) << "m=" << m << " agent " << k;
        ++held;
      } else {
        EXPECT_EIGEN_NEAR(estimates.col(k), literal_restricted(target, all_pairs(m), d), 1e-8)
            << "m=" << m << " agent " << k;
        ++estimated;
      }
    }
    EXPECT_GT(estimated, 0) << m;
  }
}

// Faults enabled in a whole formation run: deterministic, and the no-fault run is unchanged
// by a zero dropout (no draws).
TEST(RangeFaults, FormationRunsAreReproducibleAndZeroFaultsChangeNothing) {
  FormationScenario s;
  s.formation = Eigen::MatrixXd(2, 5);
  s.formation << 0, 4, 4, 0, 2, 0, 0, 4, 4, 6;
  s.start.perturbation = 0.5;
  s.noise = NoiseModel::uniform(0.05);
  SimulationOptions o;
  o.dt = 0.01;
  o.duration = 2.0;
  for (const std::string_view law : dcoupling::testing::kBothLaws) {
    s.law = dcoupling::testing::law_named(law, -2.0 * Eigen::MatrixXd::Identity(2, 2), 0.05);
    s.noise.dropout = 0.0;
    const FormationProblem clean = prepare_formation(s);
    const Eigen::MatrixXd start = formation_start(s, 3);
    const FormationResult a = simulate_formation(clean, start, o, 3);
    s.noise.dropout = 0.2;
    s.noise.outlier_probability = 0.05;
    s.noise.outlier_low = 0.5;
    s.noise.outlier_high = 3.0;
    const FormationProblem faulty = prepare_formation(s);
    const FormationResult b = simulate_formation(faulty, start, o, 3);
    const FormationResult c = simulate_formation(faulty, start, o, 3);
    EXPECT_EQ(b.final_positions, c.final_positions) << law;
    EXPECT_NE(a.final_positions, b.final_positions) << law;
    EXPECT_TRUE(b.final_positions.allFinite()) << law;
    s.noise.outlier_probability = 0.0;
  }
}

// The group's noisy estimates (8 agents' noise drawn side by side where the CPU can) against
// each agent measured alone and estimated, bit for bit, with and without NLOS outliers (drawn
// after the noise from the same generator), for groups with and without a remainder of 8.
TEST(RangeFaults, GroupEstimatesWithUniformNoiseAreEachAgentsOwnBitForBit) {
  Rng cases(77, {1});
  for (int m : {3, 8, 9, 17, 24}) {
    for (bool outliers : {false, true}) {
      const Eigen::MatrixXd target = random_matrix(cases, 2, m, 5.0);
      const DistanceCoupledFormation law(target, -1.0);
      NoiseModel noise = NoiseModel::uniform(0.05);
      if (outliers) noise.outlier_probability = 0.2, noise.outlier_high = 1.0;
      const Eigen::MatrixXd X = target + random_matrix(cases, 2, m, 0.5);
      std::vector<Rng> rngs;
      for (int k = 0; k < m; ++k)
        rngs.emplace_back(9, std::initializer_list<std::uint64_t>{static_cast<std::uint64_t>(k)});
      std::vector<Rng> alone = rngs;
      FormationWorkspace fws(2, m);
      Eigen::MatrixXd estimates(2, m);
      measured_formation_estimates(law.formation_estimator(), X, noise, rngs.data(), fws, estimates);
      for (int k = 0; k < m; ++k) {
        Eigen::VectorXd d(m);
        Eigen::VectorXd expected(2);
        measure_agent_distances(X, k, noise, alone[static_cast<std::size_t>(k)], d);
        law.estimate_agent(d, expected);
        for (int i = 0; i < 2; ++i)
          EXPECT_EQ(std::bit_cast<std::uint64_t>(estimates(i, k)), std::bit_cast<std::uint64_t>(expected[i]))
              << "m=" << m << " outliers " << outliers << " agent " << k;
        EXPECT_EQ(rngs[static_cast<std::size_t>(k)].next(), alone[static_cast<std::size_t>(k)].next())
            << "m=" << m << " agent " << k;
      }
    }
  }
}
