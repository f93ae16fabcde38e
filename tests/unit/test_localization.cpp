// Range-only localization (core): exact recovery in every mode, the per-subset cache,
// degenerate and coplanar anchors, Gauss-Newton refinement and weights, bias, statistics.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <stdexcept>

#include "dcoupling/localization/error_statistics.hpp"
#include "dcoupling/localization/range_bias.hpp"
#include "dcoupling/localization/range_localizer.hpp"
#include "eigen_testing.hpp"
#include "invalid_input_testing.hpp"

using namespace dcoupling;
using dcoupling::testing::random_matrix;

namespace {

/// Ranges from x (3-D, or 2-D) to the chosen anchors.
std::vector<RangeMeasurement> ranges_to(const Eigen::MatrixXd& anchors, const Eigen::VectorXd& x,
                                        const std::vector<int>& chosen) {
  std::vector<RangeMeasurement> m;
  for (int a : chosen) m.push_back({a, (anchors.col(a) - x).norm()});
  return m;
}

std::vector<int> all_of(int p) {
  std::vector<int> v(static_cast<std::size_t>(p));
  for (int i = 0; i < p; ++i) v[static_cast<std::size_t>(i)] = i;
  return v;
}

/// Random anchors, redrawn until they spread well in every direction (flatness >= 0.2).
Eigen::MatrixXd spread_anchors(Rng& rng, int n, int p, double scale) {
  for (;;) {
    Eigen::MatrixXd a = random_matrix(rng, n, p, scale);
    if (analyze_anchor_geometry(a).flatness >= 0.2) return a;
  }
}

/// Nearly coplanar anchors like the UWB room: a 7 x 6 m rectangle, heights within a few mm.
Eigen::MatrixXd room_anchors() {
  Eigen::MatrixXd a(3, 8);
  a << -3.42, 0.00, 3.61, 3.60, 3.57, -0.01, -3.47, -3.49,  //
      3.01, 3.01, 2.98, 0.00, -3.01, -2.97, -2.96, -0.01,   //
      1.044, 1.045, 1.046, 1.042, 1.044, 1.044, 1.045, 1.046;
  return a;
}

std::string construction_error(const Eigen::MatrixXd& anchors, const LocalizerOptions& options) {
  try {
    RangeLocalizer localizer(anchors, options);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Localizer, ExactRangesRecoverPositionFreeSolve) {
  for (int n : {2, 3}) {
    for (int trial = 0; trial < 20; ++trial) {
      Rng rng(101, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(trial)});
      const int p = n + 1 + trial % 6;
      const Eigen::MatrixXd anchors = spread_anchors(rng, n, p, 10.0);
      LocalizerOptions options;
      options.refine = trial % 2 == 1;
      RangeLocalizer localizer(anchors, options);
      const Eigen::VectorXd x = random_matrix(rng, n, 1, 15.0);
      const LocateResult r = localizer.locate(ranges_to(anchors, x, all_of(p)));
      ASSERT_EQ(r.status, LocateStatus::located) << "n=" << n << " trial=" << trial;
      EXPECT_EIGEN_NEAR(Eigen::VectorXd(r.linear), x, 1e-9) << "n=" << n << " trial=" << trial;
      EXPECT_EIGEN_NEAR(Eigen::VectorXd(r.refined), x, 1e-9) << "n=" << n << " trial=" << trial;
      EXPECT_LT(r.linear_rms_residual, 1e-9);
      EXPECT_EQ(r.refine_status, options.refine ? RefineStatus::converged : RefineStatus::not_run);
    }
  }
}

TEST(Localizer, ExactRangesRecoverPositionPlanarWithKnownHeight) {
  for (int trial = 0; trial < 20; ++trial) {
    Rng rng(103, {static_cast<std::uint64_t>(trial)});
    Eigen::MatrixXd anchors = spread_anchors(rng, 3, 4 + trial % 5, 5.0);
    for (Eigen::Index j = 0; j < anchors.cols(); ++j) anchors(2, j) = 2.0 + rng.uniform(-0.05, 0.05);
    const double height = rng.uniform(0.0, 1.5);
    Eigen::Vector3d x(rng.uniform(-4, 4), rng.uniform(-4, 4), height);
    LocalizerOptions options;
    options.dimension = 2;
    options.tag_height = height;
    options.refine = true;
    RangeLocalizer localizer(anchors, options);
    ASSERT_EQ(localizer.solve_dimension(), 2);
    const LocateResult r = localizer.locate(ranges_to(anchors, x, all_of(static_cast<int>(anchors.cols()))));
    ASSERT_EQ(r.status, LocateStatus::located);
    EXPECT_EIGEN_NEAR(Eigen::VectorXd(r.linear), Eigen::VectorXd(x.head<2>()), 1e-9) << "trial " << trial;
    EXPECT_EIGEN_NEAR(Eigen::VectorXd(r.refined), Eigen::VectorXd(x.head<2>()), 1e-9) << "trial " << trial;
    EXPECT_EQ(r.short_ranges, 0);
  }
}

TEST(Localizer, DimensionTwoWithoutHeightTakesRangesAsHorizontal) {
  Eigen::MatrixXd anchors = room_anchors();
  LocalizerOptions options;
  options.dimension = 2;
  RangeLocalizer localizer(anchors, options);
  const Eigen::Vector2d x(0.7, -1.3);
  const Eigen::MatrixXd planar = anchors.topRows(2);
  const LocateResult r = localizer.locate(ranges_to(planar, x, all_of(8)));
  EXPECT_EIGEN_NEAR(Eigen::VectorXd(r.linear), Eigen::VectorXd(x), 1e-9);
}

TEST(Localizer, EverySubsetRecoversExactlyAndIsBuiltOnce) {
  Rng rng(107);
  const Eigen::MatrixXd anchors = spread_anchors(rng, 2, 8, 6.0);
  RangeLocalizer localizer(anchors);
  std::set<std::uint64_t> masks{0xFF};  // the full set is built up front
  for (int epoch = 0; epoch < 400; ++epoch) {
    std::vector<int> chosen;
    std::uint64_t mask = 0;
    for (int a = 0; a < 8; ++a)
      if (rng.uniform01() < 0.8) chosen.push_back(a), mask |= std::uint64_t{1} << a;
    if (chosen.size() < 3) continue;
    masks.insert(mask);
    const Eigen::VectorXd x = random_matrix(rng, 2, 1, 5.0);
    const LocateResult r = localizer.locate(ranges_to(anchors, x, chosen));
    Eigen::MatrixXd subset(2, static_cast<Eigen::Index>(chosen.size()));
    for (std::size_t j = 0; j < chosen.size(); ++j)
      subset.col(static_cast<Eigen::Index>(j)) = anchors.col(chosen[j]);
    if (analyze_anchor_geometry(subset).flatness < 0.05) {  // a thin subset must be skipped, not solved
      EXPECT_EQ(r.status, LocateStatus::degenerate_anchors) << "mask " << mask;
      continue;
    }
    ASSERT_EQ(r.status, LocateStatus::located) << "mask " << mask;
    EXPECT_EQ(r.anchors_used, static_cast<int>(chosen.size()));
    EXPECT_EIGEN_NEAR(Eigen::VectorXd(r.linear), x, 1e-9) << "mask " << mask;
  }
  EXPECT_EQ(localizer.cached_subsets(), masks.size());
  EXPECT_LT(masks.size(), 200u);  // repeats happened, so the cache was exercised
}

TEST(Localizer, MeasurementOrderDoesNotMatter) {
  Rng rng(109);
  const Eigen::MatrixXd anchors = spread_anchors(rng, 3, 6, 4.0);
  RangeLocalizer localizer(anchors);
  const Eigen::VectorXd x = random_matrix(rng, 3, 1, 2.0);
  auto m = ranges_to(anchors, x, all_of(6));
  for (auto& r : m) r.range += rng.uniform(-0.1, 0.1);
  const SolvedPosition forward = localizer.locate(m).linear;
  std::reverse(m.begin(), m.end());
  EXPECT_EIGEN_NEAR(Eigen::VectorXd(localizer.locate(m).linear), Eigen::VectorXd(forward), 1e-12);
}

TEST(Localizer, TooFewAnchorsIsASkipNotAnError) {
  Rng rng(113);
  const Eigen::MatrixXd anchors = spread_anchors(rng, 2, 5, 3.0);
  RangeLocalizer localizer(anchors);
  const LocateResult r = localizer.locate(ranges_to(anchors, Eigen::Vector2d(1, 1), {0, 3}));
  EXPECT_EQ(r.status, LocateStatus::too_few_anchors);
  EXPECT_EQ(r.anchors_used, 2);
  EXPECT_FALSE(r.linear.allFinite());
  EXPECT_EQ(localizer.locate({}).status, LocateStatus::too_few_anchors);
}

TEST(Localizer, CollinearSubsetIsSkippedWithTheReason) {
  Eigen::MatrixXd anchors(2, 5);
  anchors << 0, 1, 2, 0, 5,  //
      0, 0, 0, 4, 3;
  RangeLocalizer localizer(anchors);
  const LocateResult r = localizer.locate(ranges_to(anchors, Eigen::Vector2d(1, 2), {0, 1, 2}));
  EXPECT_EQ(r.status, LocateStatus::degenerate_anchors);
  EXPECT_NE(r.reason.find("collinear"), std::string_view::npos) << r.reason;
  EXPECT_NE(r.reason.find("[0, 1, 2]"), std::string_view::npos) << r.reason;
  // The same subset plus a fourth anchor off the line is fine.
  EXPECT_EQ(localizer.locate(ranges_to(anchors, Eigen::Vector2d(1, 2), {0, 1, 2, 3})).status,
            LocateStatus::located);
}

TEST(Localizer, CoplanarAnchorsRefuseAFree3DSolveWithTheExplanation) {
  const std::string why = construction_error(room_anchors(), {});
  EXPECT_NE(why.find("coplanar"), std::string::npos) << why;
  EXPECT_NE(why.find("not observable"), std::string::npos) << why;
  EXPECT_NE(why.find("[0, 0, 1]"), std::string::npos) << why;  // the plane normal is vertical
  LocalizerOptions planar;
  planar.dimension = 2;
  planar.tag_height = 0.96;
  EXPECT_EQ(construction_error(room_anchors(), planar), "");
}

TEST(Localizer, RefusesInconsistentOptions) {
  Rng rng(127);
  const Eigen::MatrixXd flat = spread_anchors(rng, 2, 4, 3.0);
  LocalizerOptions height;
  height.tag_height = 1.0;
  EXPECT_NE(construction_error(flat, height).find("expected 3-D anchors"), std::string::npos);
  LocalizerOptions height3;
  height3.tag_height = 1.0;
  height3.dimension = 3;
  EXPECT_NE(construction_error(spread_anchors(rng, 3, 5, 3.0), height3).find("expected dimension 2"),
            std::string::npos);
  LocalizerOptions sigma;
  sigma.range_sigma = {0.1, 0.1};
  EXPECT_NE(construction_error(flat, sigma).find("expected one per anchor (4), got 2"), std::string::npos);
  sigma.range_sigma = {0.1, 0.1, 0.0, 0.1};
  EXPECT_NE(construction_error(flat, sigma).find("range sigma[2]"), std::string::npos);
  EXPECT_NE(construction_error(random_matrix(rng, 2, 65, 3.0), {}).find("expected 1 to 64 anchors, got 65"),
            std::string::npos);
}

TEST(Localizer, GuardsItsContract) {
  Rng rng(131);
  const Eigen::MatrixXd anchors = spread_anchors(rng, 2, 4, 3.0);
  RangeLocalizer localizer(anchors);
  const std::vector<RangeMeasurement> repeated{{0, 1.0}, {1, 1.0}, {0, 2.0}};
  const std::vector<RangeMeasurement> negative{{0, 1.0}, {1, -1.0}, {2, 2.0}};
  const std::vector<RangeMeasurement> outside{{0, 1.0}, {4, 1.0}, {2, 2.0}};
  const std::vector<RangeMeasurement> nan{{0, 1.0}, {1, std::nan("")}, {2, 2.0}};
  // Each names the measurement at fault by its index (InvalidInput: field, entries, got).
  using dcoupling::testing::thrown_invalid_input;
  const InvalidInput twice = thrown_invalid_input([&] { localizer.locate(repeated); });
  EXPECT_EQ(twice.field(), "measurements");
  EXPECT_EQ(twice.entries(), std::vector<std::size_t>{2});
  EXPECT_EQ(twice.got(), "anchor 0 again");
  const InvalidInput below = thrown_invalid_input([&] { localizer.locate(negative); });
  EXPECT_EQ(below.entries(), std::vector<std::size_t>{1});
  EXPECT_EQ(below.got(), "-1");
  const InvalidInput unknown = thrown_invalid_input([&] { localizer.locate(outside); });
  EXPECT_EQ(unknown.entries(), std::vector<std::size_t>{1});
  EXPECT_EQ(unknown.expected(), "an anchor index in [0, 3]");
  EXPECT_EQ(thrown_invalid_input([&] { localizer.locate(nan); }).entries(), std::vector<std::size_t>{1});
}

TEST(Localizer, RangeShorterThanHeightDifferenceIsCountedAndStillSolved) {
  Eigen::MatrixXd anchors = room_anchors();
  LocalizerOptions options;
  options.dimension = 2;
  options.tag_height = 0.0;  // 1.04 m below the anchors
  options.refine = true;
  RangeLocalizer localizer(anchors, options);
  const Eigen::Vector3d x(3.0, 2.9, 0.0);  // close to anchor 2 horizontally
  auto m = ranges_to(anchors, x, all_of(8));
  m[2].range = 0.9;  // shorter than the 1.046 m height difference
  const LocateResult r = localizer.locate(m);
  ASSERT_EQ(r.status, LocateStatus::located);
  EXPECT_EQ(r.short_ranges, 1);
  EXPECT_TRUE(r.linear.allFinite());
  EXPECT_TRUE(r.refined.allFinite());
  EXPECT_LT((r.refined - x.head<2>()).norm(), 0.5);
}

TEST(Localizer, RefinementReachesALocalMinimumOfTheRangeResiduals) {
  for (int trial = 0; trial < 20; ++trial) {
    Rng rng(137, {static_cast<std::uint64_t>(trial)});
    const Eigen::MatrixXd anchors = spread_anchors(rng, 2, 6, 5.0);
    LocalizerOptions options;
    options.refine = true;
    options.robust = false;  // the cost below sums every range
    RangeLocalizer localizer(anchors, options);
    const Eigen::VectorXd x = random_matrix(rng, 2, 1, 3.0);
    auto m = ranges_to(anchors, x, all_of(6));
    for (auto& r : m) r.range = std::max(0.0, r.range + rng.uniform(-0.3, 0.3));
    const LocateResult r = localizer.locate(m);
    ASSERT_EQ(r.refine_status, RefineStatus::converged) << "trial " << trial;
    EXPECT_LE(r.refined_rms_residual, r.linear_rms_residual + 1e-15) << "trial " << trial;
    // No nearby point has a smaller residual.
    const auto cost = [&](const Eigen::Vector2d& p) {
      double c = 0;
      for (const auto& mm : m) c += std::pow(mm.range - (anchors.col(mm.anchor) - p).norm(), 2);
      return c;
    };
    const Eigen::Vector2d best = r.refined;
    for (const Eigen::Vector2d& d : {Eigen::Vector2d(1e-4, 0), Eigen::Vector2d(0, 1e-4),
                                     Eigen::Vector2d(-1e-4, 0), Eigen::Vector2d(0, -1e-4)})
      EXPECT_GE(cost(best + d), cost(best)) << "trial " << trial;
  }
}

TEST(Localizer, WeightsDiscountANoisyAnchor) {
  double weighted_error = 0, unweighted_error = 0;
  for (int trial = 0; trial < 20; ++trial) {
    Rng rng(139, {static_cast<std::uint64_t>(trial)});
    const Eigen::MatrixXd anchors = spread_anchors(rng, 2, 6, 5.0);
    const Eigen::VectorXd x = random_matrix(rng, 2, 1, 3.0);
    auto m = ranges_to(anchors, x, all_of(6));
    for (auto& r : m) r.range += rng.uniform(-0.01, 0.01);
    m[3].range += 0.8;  // anchor 3 is bad
    LocalizerOptions plain;
    plain.refine = true;
    plain.robust = false;  // weights, not rejection, discount the anchor here
    LocalizerOptions weighted = plain;
    weighted.range_sigma = {0.01, 0.01, 0.01, 1.0, 0.01, 0.01};
    unweighted_error += (RangeLocalizer(anchors, plain).locate(m).refined - x).norm();
    weighted_error += (RangeLocalizer(anchors, weighted).locate(m).refined - x).norm();
  }
  EXPECT_LT(weighted_error, 0.25 * unweighted_error) << weighted_error << " vs " << unweighted_error;
}

TEST(AnchorGeometry, FlatnessAndNormal) {
  Eigen::MatrixXd square(2, 4);
  square << 0, 1, 1, 0, 0, 0, 1, 1;
  EXPECT_NEAR(analyze_anchor_geometry(square).flatness, 1.0, 1e-12);
  Eigen::MatrixXd line(2, 3);
  line << 0, 1, 2, 0, 1, 2;
  const AnchorGeometry g = analyze_anchor_geometry(line);
  EXPECT_NEAR(g.flatness, 0.0, 1e-12);
  EXPECT_TRUE(is_degenerate(g, 0.05));
  EXPECT_NEAR(std::abs(g.thinnest_direction.dot(Eigen::Vector2d(1, -1).normalized())), 1.0, 1e-12);
  const AnchorGeometry room = analyze_anchor_geometry(room_anchors());
  EXPECT_LT(room.flatness, 1e-3);
  EXPECT_GT(room.thinnest_direction[2], 0.999);
  EXPECT_TRUE(is_degenerate(analyze_anchor_geometry(square.leftCols(2)), 0.05));  // 2 < n + 1
}

TEST(RangeBias, SubtractsPerPairAndClampsAtZero) {
  RangeBias bias(3);
  bias.set(0, 1, 0.2);
  bias.set(2, 1, 0.5);
  EXPECT_TRUE(bias.has(0, 1));
  EXPECT_FALSE(bias.has(1, 1));
  EXPECT_FALSE(bias.has(0, 7));
  EXPECT_EQ(bias.size(), 2u);
  std::vector<RangeMeasurement> m{{0, 1.0}, {1, 1.0}, {2, 0.3}};
  EXPECT_EQ(bias.subtract(1, m), 1);
  EXPECT_DOUBLE_EQ(m[0].range, 0.8);
  EXPECT_DOUBLE_EQ(m[1].range, 1.0);
  EXPECT_DOUBLE_EQ(m[2].range, 0.0);
  std::vector<RangeMeasurement> other{{0, 1.0}};
  EXPECT_EQ(bias.subtract(0, other), 0);  // tag 0 has no entries
  EXPECT_DOUBLE_EQ(other[0].range, 1.0);
  EXPECT_EQ(dcoupling::testing::thrown_invalid_input([&] { bias.set(3, 0, 0.1); }).what(),
            std::string("bias: expected an anchor index in [0, 2], got 3"));
  EXPECT_EQ(dcoupling::testing::thrown_invalid_input([&] { bias.set(0, 0, std::nan("")); }).field(), "bias");
}

TEST(BiasCalibrator, MedianPerPairIgnoresOutliers) {
  BiasCalibrator calibrator(2);
  for (double r : {0.10, 0.12, 0.11, 5.0, 0.13}) calibrator.add(1, 0, r);
  calibrator.add(0, 2, -0.05);
  const auto pairs = calibrator.estimate();
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0].anchor, 1);  // ordered by (tag, anchor)
  EXPECT_EQ(pairs[0].tag, 0);
  EXPECT_DOUBLE_EQ(pairs[0].bias, 0.12);
  EXPECT_NEAR(pairs[0].spread, 0.01, 1e-15);  // |r - 0.12| = 0.02, 0, 0.01, 4.88, 0.01
  EXPECT_EQ(pairs[0].samples, 5u);
  EXPECT_EQ(pairs[1].tag, 2);
  EXPECT_DOUBLE_EQ(calibrator.table().get(0, 2), -0.05);
}

TEST(ErrorStatistics, KnownSample) {
  const ErrorStatistics s = summarize_errors({4.0, 1.0, 3.0, 2.0});
  EXPECT_EQ(s.count, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.p95, 3.85);  // position 0.95 * 3 = 2.85 between 3 and 4
  EXPECT_DOUBLE_EQ(s.max, 4.0);
  const ErrorStatistics empty = summarize_errors({});
  EXPECT_EQ(empty.count, 0u);
  EXPECT_TRUE(std::isnan(empty.rmse));
  const std::vector<double> one{7.0};
  EXPECT_DOUBLE_EQ(quantile_of_sorted(one, 0.95), 7.0);
}
