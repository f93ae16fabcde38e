// TDoA (range differences d_b - d_a): the single-epoch fix against exact recovery and an
// independent brute-force grid minimisation of the TDoA residual, its covariance against
// Monte Carlo, the robust test, the tracker with gating on simulated motion, and the simulator's
// error statistics. Core API, no files.
#include <gtest/gtest.h>

#include <Eigen/LU>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "dcoupling/core/random.hpp"
#include "dcoupling/localization/tdoa_localizer.hpp"
#include "invalid_input_testing.hpp"
#include "localization_fixtures.hpp"

using namespace dcoupling;
using dcoupling::testing::square_room;

namespace {

// Anchors spread in 3-D (a room with anchors at two heights).
Eigen::MatrixXd room_3d() {
  Eigen::MatrixXd a(3, 8);
  a << -3.5, 0.0, 3.5, 3.5, 3.5, 0.0, -3.5, -3.5,  //
      3.0, 3.0, 3.0, 0.0, -3.0, -3.0, -3.0, 0.0,   //
      0.3, 2.7, 0.4, 2.6, 0.2, 2.8, 0.5, 2.5;
  return a;
}

// The planar layout of data/uwb-planar: 8 anchors at about 1.04 m.
Eigen::MatrixXd room_planar() {
  Eigen::MatrixXd a(3, 8);
  a << -3.42, 0.0, 3.61, 3.60, 3.57, -0.01, -3.47, -3.49,  //
      3.01, 3.01, 2.98, 0.0, -3.01, -2.97, -2.96, -0.01,   //
      1.044, 1.045, 1.046, 1.042, 1.044, 1.044, 1.045, 1.046;
  return a;
}

double distance(const Eigen::MatrixXd& anchors, int a, const Eigen::VectorXd& x) {
  return (anchors.col(a) - x).norm();
}

// Exact differences (3-D truth x against the anchors' own coordinates).
std::vector<TdoaMeasurement> exact_tdoas(const Eigen::MatrixXd& anchors, const Eigen::VectorXd& x,
                                         const std::vector<std::pair<int, int>>& pairs) {
  std::vector<TdoaMeasurement> m;
  for (auto [a, b] : pairs) m.push_back({a, b, distance(anchors, b, x) - distance(anchors, a, x)});
  return m;
}

std::vector<std::pair<int, int>> chain(int p) {
  std::vector<std::pair<int, int>> pairs;
  for (int i = 1; i < p; ++i) pairs.emplace_back(i - 1, i);
  return pairs;
}
std::vector<std::pair<int, int>> star(int p, int reference) {
  std::vector<std::pair<int, int>> pairs;
  for (int i = 0; i < p; ++i)
    if (i != reference) pairs.emplace_back(reference, i);
  return pairs;
}
std::vector<std::pair<int, int>> all_pairs(int p) {
  std::vector<std::pair<int, int>> pairs;
  for (int i = 0; i < p; ++i)
    for (int j = i + 1; j < p; ++j) pairs.emplace_back(j, i);  // either order is a difference
  return pairs;
}

// The TDoA cost sum (m - (d_b - d_a))^2 at a 2-D point, written again from the definition
// (the oracle shares nothing with the localizer but the measurement model).
double oracle_cost(const Eigen::MatrixXd& anchors, const std::vector<TdoaMeasurement>& m, double x, double y,
                   double z) {
  double c = 0;
  for (const TdoaMeasurement& t : m) {
    const auto d = [&](int a) {
      const double dx = x - anchors(0, a), dy = y - anchors(1, a),
                   dz = anchors.rows() == 3 ? z - anchors(2, a) : 0;
      return std::sqrt(dx * dx + dy * dy + dz * dz);
    };
    const double e = t.tdoa - (d(t.anchor_b) - d(t.anchor_a));
    c += e * e;
  }
  return c;
}

// Brute force: a 5 cm grid over the room, then 2 mm over +-10 cm and 0.1 mm over +-4 mm around the best.
Eigen::Vector2d grid_minimum(const Eigen::MatrixXd& anchors, const std::vector<TdoaMeasurement>& m,
                             double z) {
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector2d at(0, 0);
  for (double x = -4.5; x <= 4.5; x += 0.05)
    for (double y = -4.0; y <= 4.0; y += 0.05) {
      const double c = oracle_cost(anchors, m, x, y, z);
      if (c < best) best = c, at = {x, y};
    }
  for (const auto& [half, spacing] : {std::pair{0.1, 2e-3}, std::pair{4e-3, 1e-4}}) {
    const Eigen::Vector2d centre = at;
    for (double dx = -half; dx <= half; dx += spacing)
      for (double dy = -half; dy <= half; dy += spacing) {
        const double c = oracle_cost(anchors, m, centre.x() + dx, centre.y() + dy, z);
        if (c < best) best = c, at = {centre.x() + dx, centre.y() + dy};
      }
  }
  return at;
}

}  // namespace

TEST(TdoaFix, ExactDifferencesRecoverThePositionFromTheLinearEstimateAlone) {
  Rng rng(30, {1});
  for (int trial = 0; trial < 40; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const bool three_d = trial % 2 == 1;
    const Eigen::MatrixXd anchors = three_d ? room_3d() : Eigen::MatrixXd(square_room());
    Eigen::VectorXd x(anchors.rows());
    for (Eigen::Index k = 0; k < x.size(); ++k) x[k] = rng.uniform(-2.5, 2.5);
    if (three_d) x[2] = rng.uniform(0.5, 2.5);
    const auto pairs = trial % 3 == 0 ? chain(8) : trial % 3 == 1 ? star(8, trial % 8) : all_pairs(8);
    TdoaOptions options;
    options.robust = false;
    TdoaLocalizer localizer(anchors, options);
    const TdoaFix fix = localizer.locate(exact_tdoas(anchors, x, pairs));
    ASSERT_EQ(fix.status, LocateStatus::located);
    // The reference range makes the distance-coupled estimate exact (W 1 = 0), before any iteration.
    EXPECT_LT((fix.linear - x).norm(), 1e-8) << fix.linear.transpose() << " vs " << x.transpose();
    EXPECT_LT((fix.refined - x).norm(), 1e-9);
    EXPECT_NEAR(fix.reference_range, distance(anchors, fix.reference_anchor, x), 1e-8);
    EXPECT_EQ(fix.used, static_cast<int>(pairs.size()));
  }
}

TEST(TdoaFix, PlanarKnownHeightRecoversExactlyFromNearlyCoplanarAnchors) {
  const Eigen::MatrixXd anchors = room_planar();
  const double height = 0.964;
  TdoaOptions options;
  options.dimension = 2;
  options.tag_height = height;
  TdoaLocalizer localizer(anchors, options);
  Rng rng(30, {2});
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d x(rng.uniform(-3, 3), rng.uniform(-2.5, 2.5), height);
    const TdoaFix fix = localizer.locate(exact_tdoas(anchors, x, trial % 2 ? chain(8) : star(8, 3)));
    ASSERT_EQ(fix.status, LocateStatus::located);
    EXPECT_LT((fix.linear - x.head<2>()).norm(), 1e-8);
    EXPECT_LT((fix.refined - x.head<2>()).norm(), 1e-9);
    EXPECT_EQ(fix.robust, RobustVerdict::consistent);
  }
}

TEST(TdoaFix, NoisyFixIsTheBruteForceGridMinimumOfTheResidual) {
  for (int planar = 0; planar < 2; ++planar) {
    const Eigen::MatrixXd anchors = planar ? room_planar() : Eigen::MatrixXd(square_room());
    const double z = 0.964;
    TdoaOptions options;
    options.robust = false;
    if (planar) options.dimension = 2, options.tag_height = z;
    TdoaLocalizer localizer(anchors, options);
    Rng rng(30, {3, static_cast<std::uint64_t>(planar)});
    for (int trial = 0; trial < 4; ++trial) {
      SCOPED_TRACE("planar " + std::to_string(planar) + " trial " + std::to_string(trial));
      Eigen::VectorXd x(anchors.rows());
      x[0] = rng.uniform(-3, 3), x[1] = rng.uniform(-2.5, 2.5);
      if (planar) x[2] = z;
      std::vector<TdoaMeasurement> m = exact_tdoas(anchors, x, trial % 2 ? chain(8) : all_pairs(8));
      for (TdoaMeasurement& t : m) t.tdoa += 0.1 * rng.normal();
      const TdoaFix fix = localizer.locate(m);
      ASSERT_EQ(fix.status, LocateStatus::located);
      const Eigen::Vector2d oracle = grid_minimum(anchors, m, z);
      EXPECT_LT((fix.refined - oracle).norm(), 2e-4)
          << fix.refined.transpose() << " vs " << oracle.transpose();
      EXPECT_LE(oracle_cost(anchors, m, fix.refined[0], fix.refined[1], z),
                oracle_cost(anchors, m, oracle[0], oracle[1], z) + 1e-12);
    }
  }
}

TEST(TdoaFix, GradientIsTheCentralDifferenceOfThePrediction) {
  const Eigen::MatrixXd anchors = room_planar();
  TdoaOptions options;
  options.dimension = 2;
  options.tag_height = 0.5;
  const TdoaLocalizer localizer(anchors, options);
  const SolvedPosition p = Eigen::Vector2d(0.7, -1.3);
  for (const TdoaMeasurement m : {TdoaMeasurement{0, 4, 0}, TdoaMeasurement{6, 2, 0}}) {
    SolvedPosition u(2);
    double h = 0;
    ASSERT_TRUE(localizer.gradient(m, p, u, h));
    EXPECT_DOUBLE_EQ(h, localizer.predicted(m, p));
    for (int k = 0; k < 2; ++k) {
      SolvedPosition plus = p, minus = p;
      plus[k] += 1e-6, minus[k] -= 1e-6;
      EXPECT_NEAR(u[k], (localizer.predicted(m, plus) - localizer.predicted(m, minus)) / 2e-6, 1e-8);
    }
  }
}

TEST(TdoaFix, CovarianceMatchesMonteCarlo) {
  const Eigen::MatrixXd anchors = square_room();
  const Eigen::Vector2d x(0.8, -0.6);
  const double sigma = 0.05;
  TdoaOptions options;
  options.sigma = sigma;
  options.robust = false;
  TdoaLocalizer localizer(anchors, options);
  const auto exact = exact_tdoas(anchors, x, chain(8));
  Rng rng(30, {4});
  const int trials = 3000;
  Eigen::MatrixXd samples(2, trials);
  for (int k = 0; k < trials; ++k) {
    auto m = exact;
    for (TdoaMeasurement& t : m) t.tdoa += sigma * rng.normal();
    samples.col(k) = localizer.locate(m).refined;
  }
  const Eigen::Vector2d mean = samples.rowwise().mean();
  const Eigen::MatrixXd centred = samples.colwise() - mean;
  const Eigen::Matrix2d empirical = centred * centred.transpose() / (trials - 1);
  const PositionCovariance model = localizer.locate(exact).covariance;
  EXPECT_LT((empirical - model).norm() / model.norm(), 0.08) << empirical << "\nvs\n" << model;
  EXPECT_LT((mean - x).norm(), 0.01);
}

TEST(TdoaFix, TooFewOrDisconnectedAnchorsAreNotLocated) {
  const Eigen::MatrixXd anchors = square_room();
  TdoaLocalizer localizer(anchors);
  const Eigen::Vector2d x(0.3, 0.2);
  // n + 1 = 3 anchors: two hyperbolae cross twice, no single-epoch fix.
  EXPECT_EQ(localizer.locate(exact_tdoas(anchors, x, {{0, 2}, {0, 4}})).status,
            LocateStatus::too_few_anchors);
  // 6 anchors in two unconnected triples: no set of n + 2 anchors linked by differences.
  const TdoaFix split = localizer.locate(exact_tdoas(anchors, x, {{0, 1}, {1, 2}, {4, 5}, {5, 6}}));
  EXPECT_EQ(split.status, LocateStatus::too_few_anchors);
  EXPECT_NE(split.reason.find("connected"), std::string_view::npos);
  // Four connected anchors suffice.
  EXPECT_EQ(localizer.locate(exact_tdoas(anchors, x, {{0, 2}, {2, 4}, {4, 6}})).status,
            LocateStatus::located);
}

TEST(TdoaFix, ContractViolationsThrow) {
  TdoaLocalizer localizer(square_room());
  const std::vector<TdoaMeasurement> same{{1, 1, 0.0}}, outside{{0, 8, 0.0}},
      twice{{0, 1, 0.5}, {1, 0, -0.5}}, infinite{{0, 1, std::numeric_limits<double>::infinity()}};
  using dcoupling::testing::thrown_invalid_input;
  EXPECT_EQ(
      thrown_invalid_input([&] { localizer.locate(same); }).what(),
      std::string("measurements[0]: expected two different anchors in a difference, got anchor 1 twice"));
  EXPECT_EQ(thrown_invalid_input([&] { localizer.locate(outside); }).got(), "8");
  // The pair measured twice: both entries.
  EXPECT_EQ(thrown_invalid_input([&] { localizer.locate(twice); }).entries(),
            (std::vector<std::size_t>{0, 1}));
  EXPECT_EQ(thrown_invalid_input([&] { localizer.locate(infinite); }).got(), "inf");
}

TEST(TdoaFix, RobustTestRejectsTheOutlierAndNeverAConsistentFit) {
  const Eigen::MatrixXd anchors = square_room();
  TdoaOptions options;
  TdoaLocalizer localizer(anchors, options);
  Rng rng(30, {5});
  int rejected_right = 0, clean_rejections = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const Eigen::Vector2d x(rng.uniform(-2.5, 2.5), rng.uniform(-2, 2));
    auto m = exact_tdoas(anchors, x, trial % 2 ? all_pairs(8) : star(8, trial % 8));
    for (TdoaMeasurement& t : m) t.tdoa += 0.03 * rng.normal();
    const TdoaFix clean = localizer.locate(m);
    clean_rejections += clean.rejected;
    EXPECT_EQ(clean.robust, RobustVerdict::consistent);
    const auto bad = static_cast<std::size_t>(trial) % m.size();
    m[bad].tdoa += (trial % 4 < 2 ? 1 : -1) * rng.uniform(1.0, 3.0);
    const TdoaFix fix = localizer.locate(m);
    if (fix.robust == RobustVerdict::rejected && fix.rejected_index == static_cast<int>(bad)) {
      ++rejected_right;
      EXPECT_LT((fix.refined - x).norm(), 0.15);
    }
  }
  EXPECT_EQ(clean_rejections, 0);
  EXPECT_GE(rejected_right, 38);
}

TEST(TdoaTracker, TracksMotionWithGatedOutliersBetterThanSingleEpochFixes) {
  const Eigen::MatrixXd anchors = room_planar();
  const double height = 0.964, sigma = 0.05;
  MeasurementSimulation simulation;
  simulation.sigma = sigma;
  simulation.seed = 7;
  simulation.nlos = NlosInjection{0.05, 0.5, 3.0, 11};
  MeasurementSimulator simulator(anchors, simulation);
  TrackerOptions options;
  options.dimension = 2;
  options.tag_height = height;
  options.range_sigma = sigma * std::sqrt(2.0);
  TdoaTracker tracker(anchors, options);
  TdoaOptions single_options;
  single_options.dimension = 2;
  single_options.tag_height = height;
  single_options.sigma = options.range_sigma;
  TdoaLocalizer single(anchors, single_options);
  TrackState state;
  std::vector<TdoaMeasurement> m;
  const std::vector<int> present{0, 1, 2, 3, 4, 5, 6, 7};
  double track_sq = 0, single_sq = 0, nees_inside = 0;
  int count = 0, rejected = 0;
  for (int k = 0; k < 1200; ++k) {
    const double t = 0.1 * k, w = 0.25;
    const Eigen::Vector3d x(2.0 * std::cos(w * t), 1.5 * std::sin(w * t), height);
    simulator.tdoas(x, present, m);
    const TrackStep step = tracker.update(state, t, m);
    ASSERT_NE(step.status, TrackStatus::waiting);
    rejected += step.rejected;
    if (k < 50) continue;  // converged from the start
    const Eigen::Vector2d e = step.filtered.head(2) - x.head<2>();
    const Eigen::Matrix2d P = step.filtered_cov.topLeftCorner(2, 2);
    track_sq += e.squaredNorm();
    nees_inside += e.dot(P.inverse() * e) <= 5.991 ? 1 : 0;
    single_sq += (single.locate(m).refined - x.head<2>()).squaredNorm();
    ++count;
  }
  const double track_rmse = std::sqrt(track_sq / count), single_rmse = std::sqrt(single_sq / count);
  EXPECT_LT(track_rmse, 0.6 * single_rmse) << track_rmse << " vs " << single_rmse;
  EXPECT_LT(track_rmse, 0.06);
  EXPECT_GT(nees_inside / count, 0.88);
  EXPECT_LT(nees_inside / count, 0.995);
  // The gate takes the outliers: about 5 % of 7 x 1200 differences, few good ones with them.
  const auto outliers = static_cast<double>(simulator.outliers());
  EXPECT_GT(outliers, 300);
  EXPECT_GT(rejected, 0.8 * outliers);
  EXPECT_LT(rejected, 1.3 * outliers);
}

TEST(TdoaTracker, WithoutGatingOutliersPullTheTrack) {
  const Eigen::MatrixXd anchors = square_room();
  MeasurementSimulation simulation;
  simulation.sigma = 0.03;
  simulation.nlos = NlosInjection{0.1, 1.0, 3.0, 5};
  TrackerOptions gated, open;
  gated.range_sigma = open.range_sigma = 0.05;
  open.gate = 0;
  double sq[2] = {0, 0};
  for (int g = 0; g < 2; ++g) {
    MeasurementSimulator simulator(anchors, simulation);
    TdoaTracker tracker(anchors, g == 0 ? gated : open);
    TrackState state;
    std::vector<TdoaMeasurement> m;
    const std::vector<int> present{0, 1, 2, 3, 4, 5, 6, 7};
    for (int k = 0; k < 400; ++k) {
      const Eigen::Vector3d x(0.02 * k - 4, 0.5, 0);
      simulator.tdoas(x, present, m);
      const TrackStep step = tracker.update(state, 0.1 * k, m);
      if (k >= 20) sq[g] += (step.filtered.head(2) - x.head<2>()).squaredNorm();
    }
  }
  EXPECT_LT(2.0 * sq[0], sq[1]);
}

TEST(TdoaSimulation, DifferencesHaveTheStatedNoiseAndOutlierFraction) {
  const Eigen::MatrixXd anchors = room_3d();
  MeasurementSimulation simulation;
  simulation.sigma = 0.04;
  simulation.pairs = TdoaPairs::star;
  MeasurementSimulator clean(anchors, simulation);
  const Eigen::Vector3d x(0.4, -0.2, 1.1);
  const std::vector<int> present{1, 2, 4, 5, 7};
  std::vector<TdoaMeasurement> m;
  double sum = 0, sq = 0;
  int n = 0;
  for (int k = 0; k < 4000; ++k) {
    clean.tdoas(x, present, m);
    ASSERT_EQ(m.size(), 4u);
    for (const TdoaMeasurement& t : m) {
      EXPECT_EQ(t.anchor_a, 1);  // star: every one against the first reported
      const double e = t.tdoa - (distance(anchors, t.anchor_b, x) - distance(anchors, t.anchor_a, x));
      sum += e, sq += e * e, ++n;
    }
  }
  EXPECT_NEAR(sum / n, 0.0, 0.002);
  EXPECT_NEAR(std::sqrt(sq / n), 0.04 * std::sqrt(2.0), 0.002);
  simulation.pairs = TdoaPairs::chain;
  simulation.nlos = NlosInjection{0.1, 0.5, 3.0, 2};
  MeasurementSimulator outlying(anchors, simulation);
  int big = 0, positive = 0;
  n = 0;
  for (int k = 0; k < 4000; ++k) {
    outlying.tdoas(x, present, m);
    for (std::size_t j = 0; j < m.size(); ++j) {
      EXPECT_EQ(m[j].anchor_a, present[j]);  // chain: consecutive reported anchors
      EXPECT_EQ(m[j].anchor_b, present[j + 1]);
      const double e =
          m[j].tdoa - (distance(anchors, m[j].anchor_b, x) - distance(anchors, m[j].anchor_a, x));
      if (std::abs(e) > 0.4) ++big, positive += e > 0 ? 1 : 0;
      ++n;
    }
  }
  EXPECT_EQ(static_cast<std::uint64_t>(big), outlying.outliers());
  EXPECT_NEAR(static_cast<double>(big) / n, 0.1, 0.01);
  EXPECT_NEAR(static_cast<double>(positive) / big, 0.5, 0.05);
}

TEST(TdoaSimulation, SameSeedSameMeasurements) {
  MeasurementSimulation simulation;
  simulation.nlos = NlosInjection{0.2, 0.5, 3.0, 4};
  MeasurementSimulator a(square_room(), simulation), b(square_room(), simulation);
  std::vector<TdoaMeasurement> ma, mb;
  std::vector<RangeMeasurement> ra, rb;
  const std::vector<int> present{0, 2, 3, 6};
  for (int k = 0; k < 50; ++k) {
    a.tdoas(Eigen::Vector3d(0.1 * k, 0, 0), present, ma);
    b.tdoas(Eigen::Vector3d(0.1 * k, 0, 0), present, mb);
    a.ranges(Eigen::Vector3d(0.1 * k, 0, 0), present, ra);
    b.ranges(Eigen::Vector3d(0.1 * k, 0, 0), present, rb);
    for (std::size_t j = 0; j < ma.size(); ++j) EXPECT_EQ(ma[j].tdoa, mb[j].tdoa);
    for (std::size_t j = 0; j < ra.size(); ++j) EXPECT_EQ(ra[j].range, rb[j].range);
  }
}
