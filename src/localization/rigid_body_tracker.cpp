#include "dcoupling/localization/rigid_body_tracker.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "dcoupling/core/invalid_input.hpp"

namespace dcoupling {
namespace {

// R(theta) o and J R(theta) o (J the rotation by +90 degrees: d(R o)/d theta).
Eigen::Vector2d rotate(double theta, const Eigen::Vector2d& o) {
  const double c = std::cos(theta), s = std::sin(theta);
  return {c * o.x() - s * o.y(), s * o.x() + c * o.y()};
}
Eigen::Vector2d perpendicular(const Eigen::Vector2d& r) { return {-r.y(), r.x()}; }

// Turn-rate standard deviation of a new track (rad/s): loose, as the speed's 1 m/s.
constexpr double kInitialTurnRateSigma = 1.0;

}  // namespace

void RigidBody::set(int tag, const Eigen::Vector2d& offset) {
  if (tag < 0) throw InvalidInput("rigid body", "a tag index >= 0", value_text(tag));
  if (!offset.allFinite()) throw InvalidInput("rigid body", "a finite tag offset");
  const auto index = static_cast<std::size_t>(tag);
  if (index >= offsets_.size()) {
    offsets_.resize(index + 1, Eigen::Vector2d::Zero());
    known_.resize(index + 1, 0);
  }
  if (!known_[index]) ++count_;
  known_[index] = 1;
  offsets_[index] = offset;
}

const Eigen::Vector2d* RigidBody::offset(int tag) const {
  if (tag < 0 || static_cast<std::size_t>(tag) >= offsets_.size() || !known_[static_cast<std::size_t>(tag)])
    return nullptr;
  return &offsets_[static_cast<std::size_t>(tag)];
}

RigidBodyTracker::RigidBodyTracker(Eigen::MatrixXd anchors, RigidBody body, TrackerOptions options)
    : options_(std::move(options)),
      body_(std::move(body)),
      localizer_(std::move(anchors), starting_fix_options(options_)) {
  options_.validate(localizer_.anchor_count(), static_cast<int>(localizer_.anchors().rows()));
  if (!std::isfinite(options_.angular_process_noise) || options_.angular_process_noise < 0)
    throw InvalidInput("angular process noise", "a finite number >= 0 (rad^2/s^3)",
                       value_text(options_.angular_process_noise));
  if (localizer_.solve_dimension() != 2)
    throw InvalidInput("rigid body", "a planar solve (a tag height, or 2-D anchors)",
                       value_text(localizer_.solve_dimension()) + "-D");
  if (body_.count() < 2)
    throw InvalidInput("rigid body", "at least two tags (the heading comes from their offsets)",
                       value_text(body_.count()));
  solve_anchors_ = localizer_.anchors().topRows(2);
  height_offset_ = Eigen::VectorXd::Zero(localizer_.anchor_count());
  if (options_.tag_height)
    height_offset_ = localizer_.anchors().row(2).transpose().array() - *options_.tag_height;
}

BodyTagEstimate RigidBodyTracker::tag_estimate(const TrackVector& x, const TrackMatrix& P, int tag) const {
  const Eigen::Vector2d* o = body_.offset(tag);
  if (!o) throw InvalidInput("rigid body", "a tag on the body", "tag " + value_text(tag));
  const Eigen::Vector2d r = rotate(x[2], *o), jr = perpendicular(r);
  BodyTagEstimate e;
  e.position = x.head(2) + r;
  e.velocity = x.segment(3, 2) + x[5] * jr;
  Eigen::Matrix<double, 2, 3> G;
  G << 1, 0, jr.x(), 0, 1, jr.y();
  e.covariance = G * P.topLeftCorner(3, 3) * G.transpose();
  return e;
}

bool RigidBodyTracker::start(RigidBodyState& state, double t, std::span<const BodyTagRanges> tags,
                             TrackStep& step) {
  // Each tag's robust refined fix, then the pose by the 2-D Procrustes fit p_k = c + R o_k.
  Eigen::Vector2d p_mean = Eigen::Vector2d::Zero(), o_mean = Eigen::Vector2d::Zero();
  Eigen::Matrix2d cov_mean = Eigen::Matrix2d::Zero();
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> pairs;  // (offset, fix)
  int used = 0, rejected = 0;
  LocateStatus status = LocateStatus::too_few_anchors;
  for (const BodyTagRanges& tag : tags) {
    const Eigen::Vector2d* o = body_.offset(tag.tag);
    if (!o) continue;
    const LocateResult fix = localizer_.locate(tag.ranges);
    if (fix.status != LocateStatus::located) {
      if (fix.status == LocateStatus::degenerate_anchors) status = fix.status;
      continue;
    }
    rejected_by_tag_[static_cast<std::size_t>(tag.tag)] = fix.rejected;
    pairs.emplace_back(*o, fix.refined.head(2));
    p_mean += fix.refined.head(2);
    o_mean += *o;
    cov_mean += fix.refined_covariance.topLeftCorner(2, 2);
    used += fix.anchors_used;
    rejected += fix.rejected;
  }
  const double k = static_cast<double>(pairs.size());
  double spread = 0;  // sum |o_k - o_mean|^2
  if (pairs.size() >= 2) {
    p_mean /= k;
    o_mean /= k;
    cov_mean /= k;
    for (const auto& [o, p] : pairs) spread += (o - o_mean).squaredNorm();
  }
  if (pairs.size() < 2 || !(spread > 1e-12)) {
    step.status = TrackStatus::waiting;
    step.locate_status = status;
    return false;
  }
  double dot = 0, cross = 0;
  for (const auto& [o, p] : pairs) {
    const Eigen::Vector2d a = o - o_mean, b = p - p_mean;
    dot += a.dot(b);
    cross += a.x() * b.y() - a.y() * b.x();
  }
  const double theta = std::atan2(cross, dot);
  state.track.started = true;
  state.track.t = t;
  state.track.lost_epochs = 0;
  state.track.x = TrackVector::Zero(6);
  state.track.x.head(2) = p_mean - rotate(theta, o_mean);
  state.track.x[2] = theta;
  state.track.P = TrackMatrix::Zero(6, 6);
  // The origin as uncertain as one fix (conservative), the heading as one fix's spread over
  // the offsets' lever arm, the rates loose.
  state.track.P.topLeftCorner(2, 2) = cov_mean;
  state.track.P(2, 2) = cov_mean.trace() / spread;
  state.track.P(3, 3) = state.track.P(4, 4) = options_.initial_speed_sigma * options_.initial_speed_sigma;
  state.track.P(5, 5) = kInitialTurnRateSigma * kInitialTurnRateSigma;
  state.has_heading.assign(state.has_heading.size(), 0);
  step.dt = 0;
  step.predicted = step.filtered = state.track.x;
  step.predicted_cov = step.filtered_cov = state.track.P;
  step.used = used;
  step.rejected = rejected;
  return true;
}

bool RigidBodyTracker::linearize(const RigidBodyState& state, int tag, const BearingPattern* pattern,
                                 int anchor, double& h, Eigen::Vector3d& g) const {
  const TrackVector& x = state.track.x;
  const Eigen::Vector2d r = rotate(x[2], *body_.offset(tag)), jr = perpendicular(r);
  const Eigen::Vector2d p = x.head(2) + r;
  Eigen::Vector2d u = p - solve_anchors_.col(anchor);
  const double dz = height_offset_[anchor];
  h = std::sqrt(u.squaredNorm() + dz * dz);
  if (!(h > 1e-9)) return false;
  u /= h;
  const auto index = static_cast<std::size_t>(tag);
  if (pattern && index < state.has_heading.size() && state.has_heading[index]) {
    const double wx = solve_anchors_(0, anchor) - p.x(), wy = solve_anchors_(1, anchor) - p.y();
    if (std::hypot(wx, wy) > 1e-9)
      add_bearing_pattern(*pattern, wx, wy, state.heading[index].x(), state.heading[index].y(),
                          options_.pattern_jacobian, h, u.x(), u.y());
  }
  g << u.x(), u.y(), u.dot(jr);  // p depends on theta through R(theta) o
  return true;
}

TrackStep RigidBodyTracker::update(RigidBodyState& state, double t, std::span<const BodyTagRanges> tags) {
  TrackStep step;
  step.t = t;
  for (const BodyTagRanges& tag : tags) measured_anchor_mask(tag.ranges, anchor_count());  // the contract
  int tag_slots = 0;
  for (const BodyTagRanges& tag : tags) tag_slots = std::max(tag_slots, tag.tag + 1);
  if (static_cast<int>(state.has_heading.size()) < tag_slots) {
    state.has_heading.resize(static_cast<std::size_t>(tag_slots), 0);
    state.heading.resize(static_cast<std::size_t>(tag_slots), Eigen::Vector2d::UnitX());
  }
  rejected_by_tag_.assign(static_cast<std::size_t>(tag_slots), 0);
  if (!state.track.started) {
    step.status = start(state, t, tags, step) ? TrackStatus::started : TrackStatus::waiting;
    return step;
  }
  const double dt = std::max(0.0, t - state.track.t);
  const double densities[3] = {options_.process_noise, options_.process_noise,
                               options_.angular_process_noise};
  predict_constant_velocity(state.track, dt, densities);
  step.dt = dt;
  step.predicted = state.track.x;
  step.predicted_cov = state.track.P;
  const TrackVector& x = state.track.x;

  // Each tag's heading for its pattern: its own velocity v + omega J R o at the prediction.
  measurements_.clear();
  for (const BodyTagRanges& tag : tags) {
    const Eigen::Vector2d* o = body_.offset(tag.tag);
    if (!o) continue;
    if (tag.pattern) {
      const Eigen::Vector2d v = x.segment(3, 2) + x[5] * perpendicular(rotate(x[2], *o));
      const double speed = v.norm();
      const auto index = static_cast<std::size_t>(tag.tag);
      if (speed > options_.pattern_min_speed && speed > 0) {
        state.has_heading[index] = 1;
        state.heading[index] = v / speed;
      } else if (!options_.pattern_hold_heading) {
        state.has_heading[index] = 0;
      }
    }
    for (const RangeMeasurement& m : tag.ranges) measurements_.push_back({tag.tag, tag.pattern, m});
  }
  Eigen::Vector3d g;
  TrackVector ph(6);
  const auto linearize_entry = [&](std::size_t i, double& h) {
    const Entry& e = measurements_[i];
    return linearize(state, e.tag, e.pattern, e.range.anchor, h, g);
  };
  sequential_gated_updates(
      state.track, measurements_.size(), linearize_entry,
      [&](std::size_t i) { return measurements_[i].range.range; }, g,
      options_.range_sigma * options_.range_sigma, options_.gate * options_.gate, ph, order_, step,
      [&](std::size_t i, bool used) {
        if (!used) ++rejected_by_tag_[static_cast<std::size_t>(measurements_[i].tag)];
      });
  state.track.t = std::max(state.track.t, t);
  step.status = TrackStatus::updated;
  if (lost_track(state.track, step, 3, options_.restart_after)) {
    TrackStep restart;
    restart.t = t;
    const std::vector<int> gated = rejected_by_tag_;
    rejected_by_tag_.assign(rejected_by_tag_.size(), 0);
    if (start(state, t, tags, restart)) {
      restart.status = TrackStatus::restarted;
      return restart;
    }
    rejected_by_tag_ = gated;  // no fix to restart from: the gated update stands
  }
  step.filtered = state.track.x;
  step.filtered_cov = state.track.P;
  return step;
}

}  // namespace dcoupling
