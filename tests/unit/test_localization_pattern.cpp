// The bearing pattern of the range error (BearingPattern, its fit, the tracker that applies it,
// the bias-file rows that carry it): trigonometric oracles written here, exact recovery of a
// known pattern from noise-free synthetic ranges, located errors for malformed pattern rows.
#include <gtest/gtest.h>

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "dcoupling/core/random.hpp"
#include "dcoupling/io/localization_pipeline.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/localization/calibration.hpp"
#include "dcoupling/localization/range_bias.hpp"
#include "dcoupling/localization/range_tracker.hpp"
#include "localization_fixtures.hpp"

using namespace dcoupling;
using dcoupling::testing::square_room;
using namespace dcoupling::io;

namespace {

// e(b) with the trigonometric functions themselves.
double pattern_by_trig(const BearingPattern& p, double b) {
  const auto& c = p.coefficients;
  return c[0] * std::cos(b) + c[1] * std::sin(b) + c[2] * std::cos(2 * b) + c[3] * std::sin(2 * b);
}

// Bearing of `anchor` seen from `tag` relative to `heading` (radians), with atan2.
double bearing_by_trig(const Eigen::Vector2d& anchor, const Eigen::Vector2d& tag,
                       const Eigen::Vector2d& heading) {
  const Eigen::Vector2d w = anchor - tag;
  return std::atan2(w.y(), w.x()) - std::atan2(heading.y(), heading.x());
}

// A path that turns through every heading: a loop around the room, position and velocity at t.
struct Loop {
  double radius_x = 2.0, radius_y = 1.5, omega = 0.15;  // about 0.26 m/s
  Eigen::Vector2d at(double t) const {
    return {radius_x * std::cos(omega * t), radius_y * std::sin(2 * omega * t) / 1.5 + 0.2};
  }
  Eigen::Vector2d velocity(double t) const {
    return {-radius_x * omega * std::sin(omega * t), radius_y * 2 * omega * std::cos(2 * omega * t) / 1.5};
  }
};

}  // namespace

TEST(BearingPattern, TermsAndBearingMatchTrigonometry) {
  Rng rng(15, {20});
  for (int trial = 0; trial < 200; ++trial) {
    BearingPattern p;
    for (double& c : p.coefficients) c = rng.uniform(-0.05, 0.05);
    const Eigen::Vector2d anchor(rng.uniform(-4, 4), rng.uniform(-4, 4)),
        tag(rng.uniform(-4, 4), rng.uniform(-4, 4));
    const double psi = rng.uniform(-std::numbers::pi, std::numbers::pi);
    const Eigen::Vector2d heading(std::cos(psi), std::sin(psi));
    const Eigen::Vector2d d = (anchor - tag).normalized();
    double cos_b = 0, sin_b = 0;
    BearingPattern::bearing(d.x(), d.y(), heading.x(), heading.y(), cos_b, sin_b);
    const double b = bearing_by_trig(anchor, tag, heading);
    EXPECT_NEAR(cos_b, std::cos(b), 1e-14) << "trial " << trial;
    EXPECT_NEAR(sin_b, std::sin(b), 1e-14) << "trial " << trial;
    EXPECT_NEAR(p.at(cos_b, sin_b), pattern_by_trig(p, b), 1e-15) << "trial " << trial;
  }
}

// Noise-free residuals e(b) from a known pattern along a loop: the fit returns it exactly.
TEST(BearingPatternFitter, RecoversAKnownPatternExactly) {
  const Eigen::MatrixXd anchors = square_room();
  const Loop loop;
  BearingPattern truth[2];
  truth[0].coefficients = {-0.013, 0.029, 0.022, -0.029};
  truth[1].coefficients = {0.028, -0.007, -0.032, 0.034};
  BearingPatternFitter fitter(true), second_only;
  BearingPattern even;  // the second harmonic of truth[0], which the default fit recovers
  even.coefficients = {0, 0, truth[0].coefficients[2], truth[0].coefficients[3]};
  for (int tag = 0; tag < 2; ++tag)
    for (int k = 0; k < 500; ++k) {
      const double t = 0.1 * k;
      const Eigen::Vector2d p = loop.at(t), h = loop.velocity(t).normalized();
      for (int a = 0; a < anchors.cols(); ++a) {
        const Eigen::Vector2d d = (anchors.col(a) - p).normalized();
        double cos_b = 0, sin_b = 0;
        BearingPattern::bearing(d.x(), d.y(), h.x(), h.y(), cos_b, sin_b);
        fitter.add(tag, pattern_by_trig(truth[tag], bearing_by_trig(anchors.col(a), p, h)), cos_b, sin_b);
        if (tag == 0)
          second_only.add(0, pattern_by_trig(even, bearing_by_trig(anchors.col(a), p, h)), cos_b, sin_b);
      }
    }
  fitter.add(5, 0.1, 1.0, 0.0);  // one sample cannot separate four terms
  std::vector<int> skipped;
  const auto fitted = fitter.estimate(&skipped);
  ASSERT_EQ(fitted.size(), 2u);
  EXPECT_EQ(skipped, std::vector<int>{5});
  for (int tag = 0; tag < 2; ++tag) {
    EXPECT_EQ(fitted[static_cast<std::size_t>(tag)].tag, tag);
    EXPECT_EQ(fitted[static_cast<std::size_t>(tag)].samples, 4000u);
    for (std::size_t k = 0; k < 4; ++k)
      EXPECT_NEAR(fitted[static_cast<std::size_t>(tag)].pattern.coefficients[k], truth[tag].coefficients[k],
                  1e-9)
          << "tag " << tag << ", term " << k;
    EXPECT_GT(fitted[static_cast<std::size_t>(tag)].rms_before, 0.01);
    EXPECT_NEAR(fitted[static_cast<std::size_t>(tag)].rms_after, 0.0, 1e-8);
  }
  const auto even_fit = second_only.estimate();
  ASSERT_EQ(even_fit.size(), 1u);
  for (std::size_t k = 0; k < 4; ++k)
    EXPECT_NEAR(even_fit[0].pattern.coefficients[k], even.coefficients[k], 1e-9) << "term " << k;
  EXPECT_EQ(even_fit[0].pattern.coefficients[0], 0.0) << "the first harmonic is not fitted";
}

// Ranges = distance + e(b) (+ noise): the tracker with the pattern has a smaller error than
// without, and its own heading (from its velocity) is what it uses.
TEST(RangeTrackerPattern, ReducesTheErrorOfPatternedRanges) {
  const Eigen::MatrixXd anchors = square_room();
  const Loop loop;
  BearingPattern pattern;
  pattern.coefficients = {0.04, -0.03, 0.05, 0.03};
  Rng rng(15, {21});
  TrackerOptions options;
  options.range_sigma = 0.03;
  // The loop's acceleration is below 0.1 m/s^2: a small q keeps the velocity, and so the
  // heading the pattern is evaluated at, steady (with q = 0.5 the heading noise eats the gain).
  options.process_noise = 0.05;
  RangeTracker with(anchors, options), without(anchors, options);
  TrackState state_with, state_without;
  double squared_with = 0, squared_without = 0;
  int count = 0;
  for (int k = 0; k < 1500; ++k) {
    const double t = 0.1 * k;
    const Eigen::Vector2d p = loop.at(t), h = loop.velocity(t).normalized();
    std::vector<RangeMeasurement> m;
    for (int a = 0; a < anchors.cols(); ++a)
      m.push_back({a, (anchors.col(a) - p).norm() +
                          pattern_by_trig(pattern, bearing_by_trig(anchors.col(a), p, h)) +
                          0.01 * rng.normal()});
    const TrackStep a = with.update(state_with, t, m, &pattern);
    const TrackStep b = without.update(state_without, t, m);
    if (k < 50) continue;  // start transient
    squared_with += (a.filtered.head(2) - p).squaredNorm();
    squared_without += (b.filtered.head(2) - p).squaredNorm();
    ++count;
  }
  const double rmse_with = std::sqrt(squared_with / count), rmse_without = std::sqrt(squared_without / count);
  EXPECT_LT(rmse_with, 0.6 * rmse_without) << "with " << rmse_with << ", without " << rmse_without;
  EXPECT_TRUE(state_with.has_heading);
  EXPECT_FALSE(state_without.has_heading);

  // A zero pattern changes nothing, bit for bit.
  RangeTracker zero_tracker(anchors, options), plain(anchors, options);
  TrackState s0, s1;
  const BearingPattern zero;
  for (int k = 0; k < 200; ++k) {
    const double t = 0.1 * k;
    std::vector<RangeMeasurement> m;
    for (int a = 0; a < anchors.cols(); ++a)
      m.push_back({a, (anchors.col(a) - loop.at(t)).norm() + 0.02 * rng.normal()});
    const TrackStep a = zero_tracker.update(s0, t, m, &zero), b = plain.update(s1, t, m);
    ASSERT_EQ(a.filtered, b.filtered) << "step " << k;
  }
}

TEST(RangeTrackerPattern, BelowTheSpeedHoldsTheLastHeadingOrDropsThePattern) {
  const Eigen::MatrixXd anchors = square_room();
  BearingPattern pattern;
  pattern.coefficients = {0.05, 0, 0, 0};
  TrackerOptions hold, off;
  off.pattern_hold_heading = false;
  RangeTracker holding(anchors, hold), dropping(anchors, off);
  for (RangeTracker* tracker : {&holding, &dropping}) {
    TrackState state;
    std::vector<RangeMeasurement> m;
    for (int a = 0; a < anchors.cols(); ++a)
      m.push_back({a, (anchors.col(a) - Eigen::Vector2d(0.3, 0.1)).norm()});
    tracker->update(state, 0, m);
    EXPECT_FALSE(state.has_heading) << "a track starts at rest";
    state.x.tail(2) << 0.0, 0.5;  // moving north
    tracker->update(state, 0.1, m, &pattern);
    ASSERT_TRUE(state.has_heading);
    EXPECT_NEAR(state.heading_x, 0.0, 1e-12);
    EXPECT_NEAR(state.heading_y, 1.0, 1e-12);
    state.x.tail(2).setZero();
    tracker->update(state, 0.2, m, &pattern);
    EXPECT_EQ(state.has_heading, tracker == &holding);
  }
  TrackerOptions bad;
  bad.pattern_min_speed = -1;
  EXPECT_THROW(RangeTracker(anchors, bad), std::invalid_argument);
}

// ---- the bias file's pattern rows ----

namespace {

const char* const kAnchors =
    "anchor_id,x,y\n"
    "A,0,0\n"
    "B,4,0\n"
    "C,0,3\n";

AnchorTable anchors_from(std::string_view text) {
  MemorySource source(text);
  return parse_anchors_csv(source, "anchors.csv");
}

std::string bias_error(std::string_view text, std::string_view anchors_text = kAnchors) {
  const AnchorTable anchors = anchors_from(anchors_text);
  IdIndex tags;
  MemorySource source(text);
  try {
    parse_bias_csv(source, "bias.csv", anchors, tags);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(BiasCsvPattern, RoundTripsThePatternRows) {
  const AnchorTable anchors = anchors_from(kAnchors);
  IdIndex tags;
  tags.intern("t1");
  tags.intern("t2");
  std::vector<BiasCalibrator::PairBias> pairs{{2, 0, 0.125, 0.01, 10}};
  BearingPatternFitter::TagPattern p;
  p.tag = 1;
  p.pattern.coefficients = {0.5, -0.25, 0.125, 1e-3};
  p.samples = 42;
  const std::vector<BearingPatternFitter::TagPattern> patterns{p};
  const std::string text =
      format_bias_csv(pairs, anchors, tags) + format_bias_pattern_csv(patterns, anchors, tags);
  EXPECT_EQ(text,
            "anchor_id,tag_id,bias,n,mad\nC,t1,0.125,10,0.01\n"
            "@cos1,t2,0.5,42,\n@sin1,t2,-0.25,42,\n@cos2,t2,0.125,42,\n@sin2,t2,0.001,42,\n");
  IdIndex tags_again;
  MemorySource source(text);
  const RangeBias bias = parse_bias_csv(source, "bias.csv", anchors, tags_again);
  EXPECT_EQ(bias.size(), 1u);
  EXPECT_EQ(bias.pattern_count(), 1u);
  EXPECT_EQ(bias.pattern(tags_again.find("t1")), nullptr);
  ASSERT_NE(bias.pattern(tags_again.find("t2")), nullptr);
  EXPECT_EQ(bias.pattern(tags_again.find("t2"))->coefficients, p.pattern.coefficients);
  // Rows in any order, and a file without pattern rows has no pattern.
  MemorySource shuffled("anchor_id,tag_id,bias\n@sin2,t,4\n@cos1,t,1\nA,t,0.1\n@cos2,t,3\n@sin1,t,2\n");
  const RangeBias other = parse_bias_csv(shuffled, "bias.csv", anchors, tags_again);
  ASSERT_NE(other.pattern(tags_again.find("t")), nullptr);
  EXPECT_EQ(other.pattern(tags_again.find("t"))->coefficients, (std::array<double, 4>{1, 2, 3, 4}));
  MemorySource old_file("anchor_id,tag_id,bias\nA,t,0.1\n");
  EXPECT_EQ(parse_bias_csv(old_file, "bias.csv", anchors, tags_again).pattern_count(), 0u);
  // An anchor named like a term writes no pattern rows (they would read as ranges to it).
  const AnchorTable odd = anchors_from("anchor_id,x,y\n@cos1,0,0\nB,1,0\n");
  EXPECT_THROW(format_bias_pattern_csv(patterns, odd, tags), std::invalid_argument);
}

TEST(BiasCsvPattern, MalformedPatternRowsNameLineAndColumn) {
  EXPECT_EQ(
      bias_error("anchor_id,tag_id,bias\n@cos1,t,0.1\n@sin1,t,0.2\n"),
      "bias.csv:2:1: anchor_id: expected all four pattern terms @cos1, @sin1, @cos2, @sin2 for tag 't', got "
      "only @cos1, @sin1 (missing @cos2, @sin2)");
  EXPECT_EQ(bias_error("anchor_id,tag_id,bias\n@cos1,t,0.1\n@cos1,t,0.2\n"),
            "bias.csv:3:1: anchor_id: expected each pattern term once per tag, got '@cos1' for tag 't' again "
            "(first "
            "on line 2)");
  EXPECT_EQ(bias_error("anchor_id,tag_id,bias\n@cos3,t,0.1\n"),
            "bias.csv:2:1: anchor_id: expected one of the anchors in anchors.csv (A, B, C) or a pattern term "
            "(@cos1, "
            "@sin1, @cos2, @sin2), got '@cos3'");
  EXPECT_EQ(bias_error("anchor_id,tag_id,bias\nA,t,0.1\n@sin2,t,inf\n"),
            "bias.csv:3:9: bias: expected a finite number, got 'inf'");
  EXPECT_EQ(bias_error("tag_id,bias,anchor_id\nt,x,@sin1\n"),
            "bias.csv:2:3: bias: expected a number (metres), got 'x'");
  // An anchor whose id is a term name is that anchor.
  EXPECT_EQ(bias_error("anchor_id,tag_id,bias\n@cos1,t,0.1\n", "anchor_id,x,y\n@cos1,0,0\nB,1,0\nC,0,1\n"),
            "(no error)");
}

// calibrate_stream with the pattern, against an oracle written here: medians per pair, the
// heading by central differences of the truth, the bearing by atan2, least squares by QR.
TEST(CalibratePattern, FitsThePatternAfterTheMediansAsTheOracleDoes) {
  const Eigen::MatrixXd room = square_room();
  std::string anchors_text = "anchor_id,x,y\n";
  for (int a = 0; a < room.cols(); ++a)
    anchors_text +=
        std::to_string(a) + "," + format_number(room(0, a)) + "," + format_number(room(1, a)) + "\n";
  const AnchorTable anchors = anchors_from(anchors_text);
  const Loop loop;
  BearingPattern truth;
  truth.coefficients = {-0.013, 0.029, 0.022, -0.029};
  const double constant[8] = {0.1, 0.2, 0.15, 0.12, 0.3, 0.08, 0.22, 0.18};
  const int epochs = 600;
  std::string ranges = "t,epoch,anchor_id,tag_id,range,gt_x,gt_y\n";
  std::vector<double> residual_of(static_cast<std::size_t>(epochs * 8));
  for (int k = 0; k < epochs; ++k) {
    const double t = 0.1 * k;
    const Eigen::Vector2d p = loop.at(t), h = loop.velocity(t).normalized();
    for (int a = 0; a < 8; ++a) {
      const double e = constant[a] + pattern_by_trig(truth, bearing_by_trig(room.col(a), p, h));
      residual_of[static_cast<std::size_t>(8 * k + a)] = e;
      ranges += format_number(t) + "," + std::to_string(k) + "," + std::to_string(a) + ",tag," +
                format_number((room.col(a) - p).norm() + e) + "," + format_number(p.x()) + "," +
                format_number(p.y()) + "\n";
    }
  }
  CalibrateSettings settings;
  settings.calibration.pattern = true;
  settings.calibration.pattern_first_harmonic = true;
  IdIndex tags;
  MemorySource source(ranges);
  CsvScanner scanner(source, "ranges.csv");
  BadRowPolicy policy(false, nullptr);
  const CalibrateResult result = calibrate_stream(anchors, tags, settings, scanner, policy);
  ASSERT_EQ(result.pairs.size(), 8u);
  ASSERT_EQ(result.patterns.size(), 1u);
  EXPECT_TRUE(result.pattern_skipped.empty());

  // The oracle. Residuals through the text (shortest round trip) and back are within 1e-15.
  double median[8];
  for (int a = 0; a < 8; ++a) {
    std::vector<double> r;
    for (int k = 0; k < epochs; ++k) r.push_back(residual_of[static_cast<std::size_t>(8 * k + a)]);
    std::sort(r.begin(), r.end());
    median[a] = 0.5 * (r[epochs / 2 - 1] + r[epochs / 2]);
    EXPECT_NEAR(result.pairs[static_cast<std::size_t>(a)].bias, median[a], 1e-12);
  }
  std::vector<Eigen::Vector4d> rows;
  std::vector<double> rhs;
  for (int k = 1; k + 1 < epochs; ++k) {
    const Eigen::Vector2d v =
        (loop.at(0.1 * (k + 1)) - loop.at(0.1 * (k - 1))) / (0.1 * (k + 1) - 0.1 * (k - 1));
    if (v.norm() <= settings.calibration.pattern_min_speed) continue;
    for (int a = 0; a < 8; ++a) {
      const double b = bearing_by_trig(room.col(a), loop.at(0.1 * k), v);
      rows.emplace_back(std::cos(b), std::sin(b), std::cos(2 * b), std::sin(2 * b));
      rhs.push_back(residual_of[static_cast<std::size_t>(8 * k + a)] - median[a]);
    }
  }
  Eigen::MatrixXd design(static_cast<Eigen::Index>(rows.size()), 4);
  for (std::size_t i = 0; i < rows.size(); ++i)
    design.row(static_cast<Eigen::Index>(i)) = rows[i].transpose();
  const Eigen::VectorXd expected = design.colPivHouseholderQr().solve(
      Eigen::Map<const Eigen::VectorXd>(rhs.data(), static_cast<Eigen::Index>(rhs.size())));
  EXPECT_EQ(result.patterns[0].samples, rows.size());
  for (std::size_t k = 0; k < 4; ++k)
    EXPECT_NEAR(result.patterns[0].pattern.coefficients[k], expected[static_cast<Eigen::Index>(k)], 1e-9)
        << "term " << k;
  // The medians took part of the pattern: the fit after them is not the pattern itself.
  EXPECT_GT(std::abs(result.patterns[0].pattern.coefficients[0] - truth.coefficients[0]), 1e-6);
}

// The core's Calibrator on epochs built in memory (no CSV): each truth model forms its own true
// distance, so exact ranges plus a constant per anchor give that constant back as the median
// for the model they were made with, and fixes without truth are counted, not used.
TEST(Calibrator, EachTruthModelGivesTheConstantBiasesBackFromEpochsInMemory) {
  Eigen::MatrixXd anchors(3, 4);
  anchors << 0, 6, 6, 0,  //
      0, 0, 5, 5,         //
      2.5, 2.4, 2.6, 2.3;
  const double bias[4] = {0.1, -0.05, 0.2, 0.07};
  const double height = 0.9;
  for (const CalibrationTruth model :
       {CalibrationTruth::horizontal, CalibrationTruth::with_gt_z, CalibrationTruth::with_height}) {
    CalibrationOptions options;
    options.truth = model;
    options.tag_height = height;
    Calibrator calibrator(anchors, options);
    for (int k = 0; k < 9; ++k) {
      TagFix fix, untruthful;
      fix.has_truth = true;
      fix.truth = Eigen::Vector3d(1.0 + 0.4 * k, 2.0 + 0.3 * k, 0.5 + 0.1 * k);
      for (int a = 0; a < 4; ++a) {
        Eigen::Vector3d d = fix.truth - anchors.col(a);
        if (model == CalibrationTruth::horizontal) d.z() = 0;
        if (model == CalibrationTruth::with_height) d.z() = height - anchors(2, a);
        fix.ranges.push_back({a, d.norm() + bias[a]});
      }
      untruthful.ranges = fix.ranges;  // has_truth false: counted, not used
      calibrator.add(CompletedEpoch{k, {&fix, &untruthful}});
    }
    const Calibration c = calibrator.finish();
    ASSERT_EQ(c.pairs.size(), 4u);
    for (int a = 0; a < 4; ++a) EXPECT_NEAR(c.pairs[static_cast<std::size_t>(a)].bias, bias[a], 1e-12) << a;
    EXPECT_EQ(c.rows_used, 36u);
    EXPECT_EQ(c.rows_without_truth, 36u);
    EXPECT_TRUE(c.patterns.empty());
  }
}
