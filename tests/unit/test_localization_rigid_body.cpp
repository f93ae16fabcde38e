// The rigid-body tracker (several tags on one platform, one planar pose filter): exact start
// and convergence on exact ranges, NEES on its own model with known noise, the gain over
// per-tag filters on the same ranges, the pipeline's records and the option rules; the fixed-lag
// smoother against the RTS smoother of the truncated track.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/random.hpp"
#include "dcoupling/localization/locate_pipeline.hpp"
#include "dcoupling/localization/rigid_body_tracker.hpp"
#include "invalid_input_testing.hpp"
#include "localization_fixtures.hpp"

using namespace dcoupling;
using dcoupling::testing::square_room;

namespace {

// Three tags on a 0.4 m platform (as the trolley of data/uwb-planar).
RigidBody three_tags() {
  RigidBody body;
  body.set(0, {-0.07, -0.14});
  body.set(1, {-0.075, 0.14});
  body.set(2, {0.20, 0.145});
  return body;
}

Eigen::Vector2d tag_at(const Eigen::Vector3d& pose, const Eigen::Vector2d& o) {
  const double c = std::cos(pose[2]), s = std::sin(pose[2]);
  return pose.head(2) + Eigen::Vector2d(c * o.x() - s * o.y(), s * o.x() + c * o.y());
}

std::vector<RangeMeasurement> ranges_from(const Eigen::MatrixXd& anchors, const Eigen::Vector2d& p, Rng* rng,
                                          double sigma) {
  std::vector<RangeMeasurement> m;
  for (int a = 0; a < anchors.cols(); ++a)
    m.push_back({a, (anchors.col(a) - p).norm() + (rng ? sigma * rng->normal() : 0.0)});
  return m;
}

struct Epoch {
  std::vector<std::vector<RangeMeasurement>> ranges;  // per tag 0..2
  std::vector<BodyTagRanges> tags;
  void bind() {
    tags.clear();
    for (std::size_t k = 0; k < ranges.size(); ++k) tags.push_back({static_cast<int>(k), ranges[k], nullptr});
  }
};

Epoch epoch_at(const Eigen::MatrixXd& anchors, const RigidBody& body, const Eigen::Vector3d& pose, Rng* rng,
               double sigma) {
  Epoch e;
  for (int k = 0; k < 3; ++k)
    e.ranges.push_back(ranges_from(anchors, tag_at(pose, *body.offset(k)), rng, sigma));
  e.bind();
  return e;
}

}  // namespace

TEST(RigidBodyTracker, StartsExactlyAndConvergesOnExactRanges) {
  // Translating at constant velocity while turning at a constant rate: inside the model, so
  // exact ranges leave no error once the rates are learnt.
  const Eigen::MatrixXd anchors = square_room();
  const RigidBody body = three_tags();
  RigidBodyTracker tracker(anchors, body);
  RigidBodyState state;
  const Eigen::Vector3d pose0(-1.0, 0.5, 0.7), rate(0.2, -0.1, 0.3);
  const double dt = 0.1;
  TrackStep step;
  for (int k = 0; k < 400; ++k) {
    const Eigen::Vector3d pose = pose0 + rate * (dt * k);
    Epoch e = epoch_at(anchors, body, pose, nullptr, 0);
    step = tracker.update(state, dt * k, e.tags);
    if (k == 0) {
      ASSERT_EQ(step.status, TrackStatus::started);
      EXPECT_NEAR((step.filtered.head(3) - pose).norm(), 0.0, 1e-9);  // Procrustes on exact fixes
      EXPECT_EQ(step.used, 24);
    } else {
      ASSERT_EQ(step.status, TrackStatus::updated);
    }
  }
  const Eigen::Vector3d pose = pose0 + rate * (dt * 399);
  EXPECT_LT((step.filtered.head(3) - pose).norm(), 1e-4);
  EXPECT_LT((step.filtered.tail(3) - rate).norm(), 1e-3);
  for (int k = 0; k < 3; ++k) {
    const BodyTagEstimate t = tracker.tag_estimate(step.filtered, step.filtered_cov, k);
    EXPECT_LT((t.position - tag_at(pose, *body.offset(k))).norm(), 1e-4);
    // v + omega J R o: the tag's velocity differs from the origin's when turning.
    const Eigen::Vector2d r = tag_at(pose, *body.offset(k)) - pose.head(2);
    EXPECT_LT((t.velocity - (rate.head(2) + rate[2] * Eigen::Vector2d(-r.y(), r.x()))).norm(), 1e-3);
  }
}

TEST(RigidBodyTracker, NeesIsConsistentOnItsOwnModelAndBeatsPerTagFilters) {
  const Eigen::MatrixXd anchors = square_room();
  const RigidBody body = three_tags();
  TrackerOptions options;
  options.process_noise = 0.2;
  options.angular_process_noise = 0.5;
  options.range_sigma = 0.05;
  options.gate = 0;
  RigidBodyTracker tracker(anchors, body, options);
  RangeTracker single(anchors, options);
  Rng rng(21, {7});
  RigidBodyState state;
  std::vector<TrackState> singles(3);
  Eigen::Vector3d pose(0, 0, 0.3), rate(0.1, 0, 0);
  const double dt = 0.1;
  const double q[3] = {options.process_noise, options.process_noise, options.angular_process_noise};
  int inside = 0, count = 0;
  double body2 = 0, single2 = 0, nees_sum = 0;
  for (int k = 0; k < 3000; ++k) {
    for (int i = 0; i < 3; ++i) {  // exact discretisation of white acceleration
      const double dv = std::sqrt(q[i] * dt) * rng.normal();
      pose[i] += rate[i] * dt + std::sqrt(q[i] * dt * dt * dt / 12.0) * rng.normal() + 0.5 * dt * dv;
      rate[i] += dv;
    }
    pose.head(2) = pose.head(2).cwiseMax(-2.5).cwiseMin(2.5);  // stay in the room (rarely active)
    Epoch e = epoch_at(anchors, body, pose, &rng, options.range_sigma);
    const TrackStep step = tracker.update(state, dt * k, e.tags);
    ASSERT_NE(step.status, TrackStatus::waiting);
    for (int tag = 0; tag < 3; ++tag) {
      const TrackStep s = single.update(singles[static_cast<std::size_t>(tag)], dt * k,
                                        e.ranges[static_cast<std::size_t>(tag)]);
      if (k < 50) continue;  // after the start transient
      const Eigen::Vector2d truth = tag_at(pose, *body.offset(tag));
      const BodyTagEstimate t = tracker.tag_estimate(step.filtered, step.filtered_cov, tag);
      const Eigen::Vector2d err = t.position - truth;
      const double nees = err.dot(Eigen::Matrix2d(t.covariance).ldlt().solve(err));
      nees_sum += nees;
      ++count;
      if (nees <= 5.991464547107979) ++inside;
      body2 += err.squaredNorm();
      single2 += (s.filtered.head(2) - truth).squaredNorm();
    }
  }
  // Tags' NEES are correlated within an epoch (one pose), so the band is that of ~2950 epochs.
  const double fraction = static_cast<double>(inside) / count;
  EXPECT_GT(fraction, 0.93);
  EXPECT_LT(fraction, 0.97);
  EXPECT_NEAR(nees_sum / count, 2.0, 0.25);  // chi-square with 2 degrees of freedom
  // 24 ranges for 3 pose coordinates against 8 for 2 per tag.
  EXPECT_LT(body2, 0.7 * single2);
}

TEST(RigidBodyTracker, WaitsForTwoTagsAndGuardsItsOptions) {
  const Eigen::MatrixXd anchors = square_room();
  const RigidBody body = three_tags();
  RigidBodyTracker tracker(anchors, body);
  RigidBodyState state;
  Epoch e = epoch_at(anchors, body, Eigen::Vector3d(0, 0, 0), nullptr, 0);
  e.tags.resize(1);  // one tag: no heading yet
  EXPECT_EQ(tracker.update(state, 0, e.tags).status, TrackStatus::waiting);
  e.bind();
  e.tags[2].tag = 7;  // not on the body: ignored
  const TrackStep started = tracker.update(state, 0, e.tags);
  EXPECT_EQ(started.status, TrackStatus::started);
  EXPECT_EQ(started.used, 16);

  RigidBody lonely;
  lonely.set(0, {0, 0});
  EXPECT_THROW(RigidBodyTracker(anchors, lonely), InvalidInput);
  Eigen::MatrixXd cube(3, 4);
  cube << 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1;
  EXPECT_THROW(RigidBodyTracker(cube, body), std::invalid_argument);  // a 3-D solve
  TrackerOptions bad;
  bad.angular_process_noise = -1;
  EXPECT_THROW(RigidBodyTracker(anchors, body, bad), InvalidInput);
}

TEST(RigidBodyTracker, ThePipelineWritesOneRecordPerTagAndRefusesTagsOffTheBody) {
  const Eigen::MatrixXd anchors = square_room();
  const RigidBody body = three_tags();
  LocateRequest request;
  request.track = true;
  request.rigid_body = true;
  LocateSettings settings = resolve(request, 8, 2);
  settings.rigid_body = &body;
  std::vector<FixRecord> records;
  LocateEvents events;
  events.record = [&](const FixRecord& r) { records.push_back(r); };
  Locator locator(anchors, settings, 2, events);
  std::vector<TagFix> fixes(3);
  const Eigen::Vector3d pose(0.5, -0.5, 1.0);
  for (int k = 0; k < 3; ++k) {
    fixes[static_cast<std::size_t>(k)].tag = k;
    fixes[static_cast<std::size_t>(k)].ranges =
        ranges_from(anchors, tag_at(pose, *body.offset(k)), nullptr, 0);
    fixes[static_cast<std::size_t>(k)].has_truth = true;
    fixes[static_cast<std::size_t>(k)].truth.head(2) = tag_at(pose, *body.offset(k));
  }
  CompletedEpoch epoch;
  for (const TagFix& f : fixes) epoch.fixes.push_back(&f);
  locator.add(epoch);
  ASSERT_EQ(records.size(), 3u);
  for (const FixRecord& r : records) EXPECT_LT(r.err, 1e-9) << "tag " << r.tag;
  EXPECT_EQ(locator.finish().rigid_body_tags, 3);

  TagFix stranger = fixes[0];
  stranger.tag = 5;
  epoch.fixes = {&stranger};
  const InvalidInput off_body = dcoupling::testing::thrown_invalid_input([&] { locator.add(epoch); });
  EXPECT_EQ(off_body.field(), "rigid body");
  EXPECT_EQ(off_body.got().substr(0, 6), "tag 5 ");

  LocateRequest single = request;
  single.track = false;
  EXPECT_THROW(single.validate(8, 2), InvalidInput);
  LocateRequest free3d = request;
  EXPECT_THROW(free3d.validate(8, 3), InvalidInput);  // 3-D anchors, no height
  free3d.height = 1.0;
  EXPECT_NO_THROW(free3d.validate(8, 3));
  LocateRequest tdoa = request;
  tdoa.tdoa = true;
  EXPECT_THROW(tdoa.validate(8, 2), InvalidInput);
}

namespace {

// Two tags walking the room, noisy ranges, epochs 0.1 s apart: the CompletedEpochs of a run.
struct Walk {
  std::vector<std::vector<TagFix>> fixes;  // per epoch, per tag
  std::vector<CompletedEpoch> epochs;
};

Walk two_tag_walk(int count) {
  const Eigen::MatrixXd anchors = square_room();
  Rng rng(31, {2});
  Walk w;
  w.fixes.resize(static_cast<std::size_t>(count));
  for (int k = 0; k < count; ++k) {
    for (int tag = 0; tag < 2; ++tag) {
      TagFix f;
      f.tag = tag;
      f.t = 0.1 * k;
      const Eigen::Vector2d p(-2.0 + 0.02 * k + 0.5 * tag, std::sin(0.05 * k) + tag);
      f.ranges = ranges_from(anchors, p, &rng, 0.05);
      f.has_truth = true;
      f.truth.head(2) = p;
      w.fixes[static_cast<std::size_t>(k)].push_back(f);
    }
  }
  for (int k = 0; k < count; ++k) {
    CompletedEpoch e;
    e.epoch = k;
    for (const TagFix& f : w.fixes[static_cast<std::size_t>(k)]) e.fixes.push_back(&f);
    w.epochs.push_back(e);
  }
  return w;
}

// The records of a smoothed run over the first `count` epochs, and after which epoch each came.
std::vector<FixRecord> smoothed_records(const Walk& w, std::size_t count, std::optional<double> lag,
                                        std::vector<std::int64_t>* written_after = nullptr) {
  LocateRequest request;
  request.smooth = true;
  request.smooth_lag = lag;
  const LocateSettings settings = resolve(request, 8, 2);
  std::vector<FixRecord> records;
  std::int64_t current = -1;
  LocateEvents events;
  events.record = [&](const FixRecord& r) {
    records.push_back(r);
    if (written_after) written_after->push_back(current);
  };
  Locator locator(square_room(), settings, 2, events);
  for (std::size_t k = 0; k < count; ++k) {
    current = static_cast<std::int64_t>(k);
    locator.add(w.epochs[k]);
  }
  current = -1;  // at finish()
  locator.finish();
  return records;
}

}  // namespace

// The fixed-lag smoother (--smooth-lag): each fix is the fixed-interval (RTS) smoother's of the
// track up to the epoch at which it is written, one lag later, to the last bit; with a lag
// longer than the track it is --smooth exactly (same records, same order).
TEST(FixedLagSmoother, IsTheRtsSmootherOfTheTrackUpToOneLagLater) {
  const Walk w = two_tag_walk(120);
  std::vector<std::int64_t> written_after;
  const std::vector<FixRecord> lagged = smoothed_records(w, w.epochs.size(), 0.95, &written_after);
  ASSERT_EQ(lagged.size(), 240u);
  for (std::size_t i = 0; i < lagged.size(); ++i) {
    const FixRecord& r = lagged[i];
    if (r.epoch + 10 < 120) {
      EXPECT_EQ(written_after[i], r.epoch + 10) << "record " << i;  // 10 epochs = 1 s >= the lag
    } else {
      EXPECT_EQ(written_after[i], -1) << "record " << i;  // the last second: at the end of input
    }
  }
  for (std::int64_t e : {0, 7, 50, 108}) {
    const std::size_t upto = static_cast<std::size_t>(std::min<std::int64_t>(e + 10, 119)) + 1;
    const std::vector<FixRecord> full = smoothed_records(w, upto, std::nullopt);
    for (int tag = 0; tag < 2; ++tag) {
      const auto find = [&](const std::vector<FixRecord>& v) {
        return *std::find_if(v.begin(), v.end(),
                             [&](const FixRecord& r) { return r.epoch == e && r.tag == tag; });
      };
      const FixRecord a = find(lagged), b = find(full);
      EXPECT_EQ(Eigen::VectorXd(a.x), Eigen::VectorXd(b.x)) << "epoch " << e << " tag " << tag;
      EXPECT_EQ(Eigen::MatrixXd(a.cov), Eigen::MatrixXd(b.cov)) << "epoch " << e << " tag " << tag;
    }
  }
  // A lag longer than the track: --smooth, record for record.
  const std::vector<FixRecord> whole = smoothed_records(w, w.epochs.size(), 1e6);
  const std::vector<FixRecord> plain = smoothed_records(w, w.epochs.size(), std::nullopt);
  ASSERT_EQ(whole.size(), plain.size());
  for (std::size_t i = 0; i < whole.size(); ++i) {
    EXPECT_EQ(plain[i].epoch, static_cast<std::int64_t>(i / 2));  // input order: epoch, then tag
    EXPECT_EQ(plain[i].tag, static_cast<int>(i % 2));
    EXPECT_EQ(whole[i].epoch, plain[i].epoch);
    EXPECT_EQ(whole[i].tag, plain[i].tag);
    EXPECT_EQ(Eigen::VectorXd(whole[i].x), Eigen::VectorXd(plain[i].x)) << i;
  }
  LocateRequest bad;
  bad.track = true;
  bad.smooth_lag = 1.0;
  EXPECT_THROW(bad.validate(8, 2), InvalidInput);  // needs smooth
  bad.smooth = true;
  bad.smooth_lag = 0.0;
  EXPECT_THROW(bad.validate(8, 2), InvalidInput);  // > 0
}
