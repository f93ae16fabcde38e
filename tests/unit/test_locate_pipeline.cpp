// The localization pipeline without formats: LocateRequest::validate() (the option rules
// shared by the command line and Python) and Locator (epochs in, records and statistics out).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/localization/locate_pipeline.hpp"

namespace dcoupling {
namespace {

// The field of the InvalidInput that validate() throws, or "" when it accepts.
std::string refused(const LocateRequest& request, const OptionSpelling& spell = {}) {
  try {
    request.validate(4, 2, spell);
  } catch (const InvalidInput& e) {
    return e.field();
  }
  return "";
}

TEST(LocateRequest, EachRuleNamesItsOptionAsTheCallerSpellsIt) {
  EXPECT_EQ(refused({}), "");
  LocateRequest r;
  r.refine = true;
  r.track = true;
  EXPECT_EQ(refused(r), "refine");
  r = {};
  r.weights = {0.1, 0.1, 0.1, 0.1};
  EXPECT_EQ(refused(r), "weights");
  r.refine = true;
  EXPECT_EQ(refused(r), "");
  r.weights.pop_back();  // one sigma per anchor
  EXPECT_EQ(refused(r), "weights");
  r = {};
  r.smooth_covariance = SmoothCovariance::rts;
  EXPECT_EQ(refused(r), "smooth_covariance");
  r.smooth = true;
  EXPECT_EQ(refused(r), "");
  r = {};
  r.nlos_seed = 3;
  EXPECT_EQ(refused(r), "nlos_seed");
  r.inject_nlos = 0.05;
  EXPECT_EQ(refused(r), "");
  r.nlos_extra = std::pair{3.0, 1.0};
  EXPECT_EQ(refused(r), "nlos_extra");
  r = {};
  r.inject_nlos = 1.5;
  EXPECT_EQ(refused(r), "inject_nlos");
  r = {};
  r.gate = -1;
  EXPECT_EQ(refused(r), "gate");
  r = {};
  r.dimension = 4;
  EXPECT_EQ(refused(r), "dimension");
  r = {};
  r.min_flatness = 1.0;
  EXPECT_EQ(refused(r), "min_flatness");
  r = {};
  r.height = 2e6;
  EXPECT_EQ(refused(r), "height");
  r = {};
  r.process_noise = std::nan("");
  EXPECT_EQ(refused(r, [](std::string_view o) { return "--" + std::string(o); }), "--process_noise");
}

TEST(Locator, ExactRangesGiveTheTruthAndItsStatistics) {
  // Four anchors, a tag at (1, 2) then (2, 1) with exact ranges: the records are the truth.
  Eigen::MatrixXd anchors(2, 4);
  anchors << 0, 5, 5, 0, 0, 0, 5, 5;
  const LocateSettings settings = resolve(LocateRequest{}, 4, 2);
  std::vector<FixRecord> records;
  LocateEvents events;
  events.record = [&](const FixRecord& r) { records.push_back(r); };
  Locator locator(anchors, settings, 2, events);
  const Eigen::Vector2d truth[2] = {{1, 2}, {2, 1}};
  for (int e = 0; e < 2; ++e) {
    TagFix fix;
    fix.t = e;
    fix.has_truth = true;
    fix.truth.head<2>() = truth[e];
    for (int a = 0; a < 4; ++a) fix.ranges.push_back({a, (anchors.col(a) - truth[e]).norm()});
    CompletedEpoch epoch{e, {&fix}};
    locator.add(epoch);
  }
  const LocateStatistics& s = locator.finish();
  ASSERT_EQ(records.size(), 2u);
  for (int e = 0; e < 2; ++e) {
    EXPECT_NEAR(records[e].x[0], truth[e][0], 1e-12);
    EXPECT_NEAR(records[e].x[1], truth[e][1], 1e-12);
    EXPECT_TRUE(records[e].has_truth);
    EXPECT_NEAR(records[e].err, 0.0, 1e-12);
    EXPECT_EQ(records[e].velocity.size(), 0);
    EXPECT_EQ(records[e].epoch, e);
  }
  EXPECT_EQ(s.fixes, 2u);
  EXPECT_EQ(s.located, 2u);
  EXPECT_EQ(s.error.count, 2u);
  EXPECT_EQ(s.mode, "single");
  EXPECT_EQ(s.nees_count, 2u);  // e = 0: inside the bound
  EXPECT_EQ(s.nees_inside_95, 1.0);
}

TEST(Locator, TooFewRangesAreSkippedWithTheirReason) {
  Eigen::MatrixXd anchors(2, 3);
  anchors << 0, 5, 0, 0, 0, 5;
  const LocateSettings settings = resolve(LocateRequest{}, 3, 2);
  int skipped = 0;
  LocateEvents events;
  events.skipped = [&](const TagFix&, std::int64_t, LocateStatus status, const std::string& why) {
    ++skipped;
    EXPECT_EQ(status, LocateStatus::too_few_anchors);
    EXPECT_NE(why.find("2 anchor(s) reported"), std::string::npos) << why;
  };
  Locator locator(anchors, settings, 0, events);
  TagFix fix;
  fix.ranges = {{0, 1.0}, {1, 4.5}};
  locator.add(CompletedEpoch{0, {&fix}});
  const LocateStatistics& s = locator.finish();
  EXPECT_EQ(skipped, 1);
  EXPECT_EQ(s.skipped(), 1u);
  EXPECT_EQ(s.skipped_by_reason.at("too_few_anchors"), 1u);
  EXPECT_FALSE(s.has_error);
}

TEST(Locator, RefineScoresBothTheRefinedAndTheLinearPosition) {
  // Noisy ranges: the linear and refined positions differ, each scored against the truth.
  Eigen::MatrixXd anchors(2, 4);
  anchors << 0, 5, 5, 0, 0, 0, 5, 5;
  LocateRequest request;
  request.refine = true;
  request.robust = false;
  const LocateSettings settings = resolve(request, 4, 2);
  std::vector<FixRecord> records;
  LocateEvents events;
  events.record = [&](const FixRecord& r) { records.push_back(r); };
  Locator locator(anchors, settings, 2, events);
  const Eigen::Vector2d truth(1, 2);
  TagFix fix;
  fix.has_truth = true;
  fix.truth.head<2>() = truth;
  const double noise[4] = {0.05, -0.04, 0.03, 0.06};
  for (int a = 0; a < 4; ++a) fix.ranges.push_back({a, (anchors.col(a) - truth).norm() + noise[a]});
  locator.add(CompletedEpoch{0, {&fix}});
  const LocateStatistics& s = locator.finish();
  ASSERT_EQ(records.size(), 1u);
  const FixRecord& r = records[0];
  ASSERT_EQ(r.x_linear.size(), 2);
  EXPECT_GT((r.x - r.x_linear).norm(), 1e-6);
  EXPECT_EQ(r.err, (r.x - truth).norm());
  EXPECT_EQ(r.err_linear, (r.x_linear - truth).norm());
  EXPECT_EQ(s.error_linear.count, 1u);
  EXPECT_EQ(s.error_linear.max, r.err_linear);
}

TEST(Locator, ATrackRestartsWhenTimeGoesBackwardsUnlessTheCallerRefuses) {
  Eigen::MatrixXd anchors(2, 4);
  anchors << 0, 5, 5, 0, 0, 0, 5, 5;
  LocateRequest request;
  request.track = true;
  const LocateSettings settings = resolve(request, 4, 2);
  const Eigen::Vector2d truth(1, 2);
  std::vector<TagFix> fixes(4);
  const double times[4] = {1, 2, 3, 0.5};
  for (int e = 0; e < 4; ++e) {
    fixes[e].t = times[e];
    for (int a = 0; a < 4; ++a) fixes[e].ranges.push_back({a, (anchors.col(a) - truth).norm()});
  }
  std::vector<FixRecord> records;
  LocateEvents events;
  events.record = [&](const FixRecord& r) { records.push_back(r); };
  Locator resetting(anchors, settings, 0, events);
  for (int e = 0; e < 4; ++e) resetting.add(CompletedEpoch{e, {&fixes[e]}});
  EXPECT_EQ(resetting.finish().track_resets, 1u);
  ASSERT_EQ(records.size(), 4u);
  EXPECT_EQ(records[3].cov(0, 0), records[0].cov(0, 0));  // started afresh, as the first fix
  double seen = 0;
  events.time_backwards = [&](const TagFix&, std::int64_t, double previous_t) { seen = previous_t; };
  Locator told(anchors, settings, 0, events);
  for (int e = 0; e < 4; ++e) told.add(CompletedEpoch{e, {&fixes[e]}});
  EXPECT_EQ(seen, 3.0);
}

}  // namespace
}  // namespace dcoupling
