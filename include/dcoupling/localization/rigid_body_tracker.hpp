#pragma once
/// Tracking several tags carried by one rigid platform (a trolley, a robot) together: one
/// extended Kalman filter for the platform's planar pose instead of one per tag.
///
/// State [x, y, theta, vx, vy, omega]: the body origin, its heading and their rates, constant
/// velocity and constant turn rate with white accelerations of density q (process_noise,
/// m^2/s^3) and q_theta (angular_process_noise, rad^2/s^3) — the prediction of
/// predict_constant_velocity with one density per coordinate. Tag k sits at o_k in the body
/// frame, so at p_k = [x, y] + R(theta) o_k, and a range from it to anchor a has the model
///   rho = sqrt(|p_k - a|^2 + dz^2) (+ the tag's bearing pattern e(b)),
///   d rho / d[x, y] = u,  d rho / d theta = u . (J R o_k),  u = (p_k - a) / rho, J = [0 -1; 1 0].
/// Every range of every tag in an epoch is a scalar update, gated and ordered as in
/// RangeTracker (the most consistent first). All tags' ranges constrain the same three
/// unknowns, so an epoch of 3 tags x 8 anchors fits 3 pose coordinates with 24 ranges instead
/// of 2 coordinates with 8 per tag: on data/uwb-planar the tags' errors are only weakly
/// correlated (0.05-0.5), so the pose averages much of them out (docs/localization.md).
///
/// Start and restart: from the robust refined single-epoch fixes of the tags of one epoch
/// (at least two tags at distinct offsets): theta by the 2-D Procrustes fit of the offsets
/// onto the fixes, the origin from the centroids. After restart_after consecutive epochs with
/// more ranges rejected than kept, the filter restarts the same way.
#include <Eigen/Core>
#include <span>
#include <vector>

#include "dcoupling/localization/range_tracker.hpp"

namespace dcoupling {

/// Where the tags sit on the platform: per tag index (the caller's), its planar offset in the
/// body frame (metres; x forward, y left, the heading theta measured counter-clockwise).
class RigidBody {
 public:
  /// offset finite; a tag set twice keeps the last.
  void set(int tag, const Eigen::Vector2d& offset);
  /// The tag's offset, or null when the tag is not on the platform.
  const Eigen::Vector2d* offset(int tag) const;
  int count() const { return count_; }

 private:
  std::vector<Eigen::Vector2d> offsets_;
  std::vector<char> known_;
  int count_ = 0;
};

/// One tag's ranges of an epoch (constant bias removed), with its bearing pattern or null.
struct BodyTagRanges {
  int tag = 0;
  std::span<const RangeMeasurement> ranges;
  const BearingPattern* pattern = nullptr;
};

/// The platform filter's state between epochs (track: 6 entries) and each tag's last heading
/// for its bearing pattern.
struct RigidBodyState {
  TrackState track;
  std::vector<char> has_heading;
  std::vector<Eigen::Vector2d> heading;
};

/// One tag's position, velocity and position covariance from the platform's state.
struct BodyTagEstimate {
  SolvedPosition position, velocity;
  PositionCovariance covariance;
};

class RigidBodyTracker {
 public:
  /// anchors: d x p; options.dimension must give a planar solve (2, or a tag height with 3-D
  /// anchors). Throws std::invalid_argument (InvalidInput) for bad options, a 3-D solve or a
  /// body with fewer than two tags.
  RigidBodyTracker(Eigen::MatrixXd anchors, RigidBody body, TrackerOptions options = {});

  const TrackerOptions& options() const { return options_; }
  const RigidBody& body() const { return body_; }
  int anchor_count() const { return localizer_.anchor_count(); }

  /// One epoch at time t: the ranges of the tags that reported (tags not on the body are
  /// ignored; each tag at most once). The step's vectors are the platform's [x, y, theta, vx,
  /// vy, omega]; used / rejected count the ranges of all tags.
  TrackStep update(RigidBodyState& state, double t, std::span<const BodyTagRanges> tags);

  /// Tag `tag`'s estimate from a platform state x (6) and covariance P (6 x 6): p_k and
  /// v + omega J R o_k, the position's covariance G P G^T with G = [I, J R o_k, 0].
  BodyTagEstimate tag_estimate(const TrackVector& x, const TrackMatrix& P, int tag) const;
  /// The last update's ranges not used, per tag index (the gate, or the starting fixes'
  /// robust tests); tags beyond the vector had none.
  std::span<const int> rejected_by_tag() const { return rejected_by_tag_; }

 private:
  bool start(RigidBodyState& state, double t, std::span<const BodyTagRanges> tags, TrackStep& step);
  /// h and the gradient (x, y, theta) of tag `tag`'s range to anchor `anchor` at the state.
  bool linearize(const RigidBodyState& state, int tag, const BearingPattern* pattern, int anchor, double& h,
                 Eigen::Vector3d& g) const;

  TrackerOptions options_;
  RigidBody body_;
  RangeLocalizer localizer_;
  Eigen::MatrixXd solve_anchors_;
  Eigen::VectorXd height_offset_;
  // Workspace: (score, index into measurements_) and the epoch's ranges with their tags.
  struct Entry {
    int tag;
    const BearingPattern* pattern;
    RangeMeasurement range;
  };
  std::vector<Entry> measurements_;
  std::vector<std::pair<double, int>> order_;
  std::vector<int> rejected_by_tag_;
};

}  // namespace dcoupling
