// RangeLocalizer::locate allocates nothing once the epoch's anchor subset has been seen:
// linear and refined, free and planar solves, and the bias subtraction before them.
#include <gtest/gtest.h>

#include <vector>

#include "allocation_counter.hpp"
#include "dcoupling/localization/range_bias.hpp"
#include "dcoupling/localization/range_localizer.hpp"

using namespace dcoupling;
using dcoupling::testing::allocation_count;

namespace {

Eigen::MatrixXd room() {
  Eigen::MatrixXd a(3, 8);
  a << -3.4, 0.0, 3.6, 3.6, 3.6, 0.0, -3.5, -3.5,  //
      3.0, 3.0, 3.0, 0.0, -3.0, -3.0, -3.0, 0.0,   //
      1.04, 1.05, 1.04, 1.05, 1.04, 1.05, 1.04, 2.5;
  return a;
}

std::size_t allocations_for(const LocalizerOptions& options, int epochs) {
  const Eigen::MatrixXd anchors = room();
  RangeLocalizer localizer(anchors, options);
  RangeBias bias(8);
  for (int a = 0; a < 8; ++a) bias.set(a, 0, 0.1);
  // Two subsets alternate: all anchors, and all but anchor 3.
  std::vector<RangeMeasurement> full, partial;
  const Eigen::Vector3d x(0.4, -0.7, 0.96);
  for (int a = 0; a < 8; ++a) {
    full.push_back({a, (anchors.col(a) - x).norm() + 0.1 + 0.01 * a});
    if (a != 3) partial.push_back(full.back());
  }
  std::vector<RangeMeasurement> work;
  work.reserve(8);
  const auto one_epoch = [&](int k) {
    work.assign((k % 2 ? partial : full).begin(), (k % 2 ? partial : full).end());
    bias.subtract(0, work);
    const LocateResult r = localizer.locate(work);
    EXPECT_EQ(r.status, LocateStatus::located);
  };
  one_epoch(0);
  one_epoch(1);  // both subsets are now cached
  const std::size_t before = allocation_count();
  for (int k = 0; k < epochs; ++k) one_epoch(k);
  return allocation_count() - before;
}

}  // namespace

TEST(NoAllocation, LocalizerEpochsAfterTheSubsetIsCached) {
  if (!dcoupling::testing::allocation_counting()) GTEST_SKIP() << "malloc cannot be counted in this build";
  LocalizerOptions planar;
  planar.dimension = 2;
  planar.tag_height = 0.96;
  LocalizerOptions refined = planar;
  refined.refine = true;
  refined.range_sigma.assign(8, 0.05);
  LocalizerOptions free3d;  // the eighth anchor is high, so 3-D is observable
  free3d.refine = true;
  for (const LocalizerOptions& options : {planar, refined, free3d})
    EXPECT_EQ(allocations_for(options, 1000), 0u)
        << "refine " << options.refine << " dimension " << options.dimension;
}

TEST(NoAllocation, LocalizerCacheMissAllocatesSoTheCounterIsLive) {
  if (!dcoupling::testing::allocation_counting()) GTEST_SKIP() << "malloc cannot be counted in this build";
  LocalizerOptions planar;
  planar.dimension = 2;
  planar.tag_height = 0.96;
  planar.robust = false;  // the robust test would also build the leave-one-out subsets
  RangeLocalizer localizer(room(), planar);
  const std::vector<RangeMeasurement> subset{{0, 4.0}, {2, 4.0}, {4, 4.0}, {6, 4.0}};
  const std::size_t before = allocation_count();
  localizer.locate(subset);  // a new subset: builds its estimator
  EXPECT_GT(allocation_count() - before, 0u);
  EXPECT_EQ(localizer.cached_subsets(), 2u);
}

// The robust path: an outlier rejected (the leave-one-out subsets), and three outliers that no
// one or two rejections explain (every single and pair subset tried); once each epoch's subsets
// are cached, nothing allocates.
TEST(NoAllocation, RobustFixWithOutliersAfterTheLeaveOneOutSubsetsAreCached) {
  if (!dcoupling::testing::allocation_counting()) GTEST_SKIP() << "malloc cannot be counted in this build";
  LocalizerOptions planar;
  planar.dimension = 2;
  planar.tag_height = 0.96;
  for (const bool refine : {false, true}) {
    planar.refine = refine;
    const Eigen::MatrixXd anchors = room();
    RangeLocalizer localizer(anchors, planar);
    const Eigen::Vector3d x(0.4, -0.7, 0.96);
    std::vector<RangeMeasurement> one_outlier, three_outliers;
    for (int a = 0; a < 8; ++a) {
      const double r = (anchors.col(a) - x).norm();
      one_outlier.push_back({a, r + (a == 5 ? 2.0 : 0.0)});
      three_outliers.push_back({a, r + (a == 1 ? 1.5 : a == 4 ? 2.5 : a == 6 ? 1.0 : 0.0)});
    }
    const auto epoch = [&](int k) {
      const LocateResult r = localizer.locate(k % 2 ? three_outliers : one_outlier);
      EXPECT_EQ(r.status, LocateStatus::located);
      return r.robust;
    };
    EXPECT_EQ(epoch(0), RobustVerdict::rejected);
    const RobustVerdict many = epoch(1);
    EXPECT_NE(many, RobustVerdict::consistent);
    const std::size_t before = allocation_count();
    for (int k = 0; k < 1000; ++k) epoch(k);
    EXPECT_EQ(allocation_count() - before, 0u)
        << "refine " << refine << ", three outliers: " << to_string(many);
  }
}
