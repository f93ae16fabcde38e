#pragma once
/// Tracking on the ranges themselves: one extended Kalman filter per tag with a
/// constant-velocity model, every range a scalar measurement (tightly coupled), so an epoch
/// with one or two anchors still updates the track.
///
/// State [p; v] (2n: n = 2 planar, 3 free), transition over dt
///   F = [I, dt I; 0, I],  Q = q [dt^3/3 I, dt^2/2 I; dt^2/2 I, dt I]
/// (q = process_noise, the white-acceleration spectral density, m^2/s^3). A range r to
/// anchor a has the model rho(p) = sqrt(|p - a|^2 + dz^2) (dz = z_a - Z with a known tag
/// height, else 0) and variance range_sigma^2.
///
/// NLOS gating: each range's innovation nu = r - rho(p) against its variance
/// S = H P H^T + sigma^2 is tested, nu^2 / S <= gate^2 (a chi-square test with 1 degree of
/// freedom; gate 3 keeps 99.73 % of good ranges). Ranges are processed in order of their
/// normalised innovation at the prediction, the most consistent first, so an outlier is
/// tested against a state the good ranges have already tightened.
///
/// Start and restart: the first epoch with a (robust, refined) single-epoch fix initialises
/// the position and its covariance from that fix, the velocity at 0 with standard deviation
/// initial_speed_sigma. After restart_after consecutive epochs in which the gate rejected
/// more ranges than it kept (the track has lost the tag), the filter restarts the same way.
#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "dcoupling/core/random.hpp"
#include "dcoupling/localization/range_bias.hpp"
#include "dcoupling/localization/range_localizer.hpp"

namespace dcoupling {

/// [p; v], 2n entries (n = 2 or 3), inline.
using TrackVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 6, 1>;
using TrackMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, 6>;

struct TrackerOptions {
  /// As LocalizerOptions: 0 = the anchors' dimension; 2 with 3-D anchors = planar.
  int dimension = 0;
  std::optional<double> tag_height;
  /// White-acceleration spectral density q (m^2/s^3). Default tuned on data/uwb-planar.
  double process_noise = 0.5;
  /// Range standard deviation (metres). Default tuned on data/uwb-planar.
  double range_sigma = 0.12;
  /// RigidBodyTracker: white angular-acceleration density of the heading (rad^2/s^3); on
  /// data/uwb-planar 0.1-2 give the same RMSE on the tuning windows (docs/localization.md).
  double angular_process_noise = 0.5;
  /// Innovation gate in standard deviations (nu^2 / S <= gate^2); 0 disables gating.
  double gate = 3.0;
  double initial_speed_sigma = 1.0;  ///< m/s
  int restart_after = 5;             ///< epochs
  /// Options of the single-epoch fix that starts the track (dimension and height are
  /// taken from above; robust and refined by default).
  double min_flatness = 0.05;
  double robust_threshold = 0.5;
  /// Bearing pattern: horizontal speed (m/s) above which the velocity gives the heading.
  double pattern_min_speed = 0.1;
  /// Below pattern_min_speed: hold the last heading (true) or use the constants only.
  bool pattern_hold_heading = true;
  /// Include de/dp (through the bearing) in the measurement Jacobian (on data/uwb-planar it
  /// changes the RMSE by under 1 %: de/dp is about |e| / distance).
  bool pattern_jacobian = true;

  /// Throws InvalidInput naming the option (and the starting fix's options) when inconsistent.
  void validate(int anchor_count, int anchor_dimension) const;
};

/// What one tag's filter knows between epochs; default: not started.
struct TrackState {
  bool started = false;
  double t = 0.0;  ///< time of the last update (seconds)
  TrackVector x;   ///< [p; v]
  TrackMatrix P;
  int lost_epochs = 0;  ///< consecutive epochs with more ranges rejected than kept
  /// Last heading from the velocity (unit, horizontal), for the bearing pattern.
  bool has_heading = false;
  double heading_x = 1.0, heading_y = 0.0;
};

enum class TrackStatus {
  waiting,    ///< not started: no single-epoch fix yet (nothing to report)
  started,    ///< initialised from this epoch's fix
  restarted,  ///< the track was lost and restarted from this epoch's fix
  updated,    ///< predicted and updated with this epoch's ranges (maybe all rejected)
};
const char* to_string(TrackStatus status);

/// One epoch of one tag: enough for the fixed-interval smoother.
struct TrackStep {
  TrackStatus status = TrackStatus::waiting;
  double t = 0.0;
  double dt = 0.0;            ///< since the previous step (0 for started / restarted)
  TrackVector predicted;      ///< F x (equals `filtered` for started / restarted)
  TrackMatrix predicted_cov;  ///< F P F^T + Q
  TrackVector filtered;
  TrackMatrix filtered_cov;
  int used = 0;      ///< ranges in the update (or in the starting fix)
  int rejected = 0;  ///< ranges the gate (or the starting fix's robust test) rejected
  /// For waiting: why there is no fix (LocateStatus of the single-epoch attempt).
  LocateStatus locate_status = LocateStatus::located;
};

/// Starts `state` at time t from a single-epoch fix (position, covariance): zero velocity with
/// standard deviation speed_sigma per axis; `step` records it (dt 0, predicted = filtered).
void start_track(TrackState& state, double t, const SolvedPosition& position,
                 const PositionCovariance& covariance, double speed_sigma, int used, int rejected,
                 TrackStep& step);

/// The single-epoch localizer's options a track starts from: refined and robust, with the
/// tracker's dimension, tag height, robust threshold, flatness and range sigma.
LocalizerOptions starting_fix_options(const TrackerOptions& options);

/// The model (anchors, noise, the single-epoch localizer that starts tracks); each tag
/// has its own TrackState. update() does not allocate once the starting fix's anchor
/// subsets are cached.
class RangeTracker {
 public:
  /// anchors: d x p as for RangeLocalizer. Throws std::invalid_argument for bad options or
  /// degenerate anchors (the RangeLocalizer's message).
  RangeTracker(Eigen::MatrixXd anchors, TrackerOptions options = {});

  int solve_dimension() const { return localizer_.solve_dimension(); }
  int anchor_count() const { return localizer_.anchor_count(); }
  const TrackerOptions& options() const { return options_; }

  /// One epoch of one tag at time t (not before state.t once started; an earlier t is
  /// taken as dt = 0). Measurements as for RangeLocalizer::locate (any number, each
  /// anchor at most once; the same contract checks). `pattern`: the tag's bearing pattern
  /// (ranges already have the constant bias removed), or null.
  TrackStep update(TrackState& state, double t, std::span<const RangeMeasurement> measurements,
                   const BearingPattern* pattern = nullptr);

 private:
  void start(TrackState& state, double t, const LocateResult& fix, TrackStep& step) const;

  TrackerOptions options_;
  RangeLocalizer localizer_;
  Eigen::MatrixXd solve_anchors_;
  Eigen::VectorXd height_offset_;
  // Workspace: this epoch's ranges in processing order.
  std::vector<std::pair<double, int>> order_;
};

/// The prediction of the constant-velocity model over dt >= 0 in place: x <- F x,
/// P <- F P F^T + Q (the file comment's F and Q, q = process noise). Shared by RangeTracker and
/// TdoaTracker.
void predict_constant_velocity(TrackState& state, double dt, double process_noise);
/// The same with one density per coordinate (densities.size() = state.x.size() / 2).
void predict_constant_velocity(TrackState& state, double dt, std::span<const double> densities);

/// The bearing pattern's share of a range from a tag to an anchor w = a - p away
/// (horizontally; |w| > 0), the tag heading (heading_x, heading_y): adds e(b) to h and, with
/// `jacobian`, de/dp = de/db db/dp (db/dp = (w_y, -w_x) / |w|^2) to (gx, gy). Shared by the
/// per-tag and the rigid-body trackers.
void add_bearing_pattern(const BearingPattern& pattern, double wx, double wy, double heading_x,
                         double heading_y, bool jacobian, double& h, double& gx, double& gy);

/// One scalar measurement update of a Kalman filter whose measurement row is `g` on the first
/// g.size() state entries and 0 after: ph = P H^T, S = H ph + variance; with gate2 > 0 and
/// nu^2 > gate2 S nothing changes and false is returned, else x += ph nu / S and
/// P -= ph ph^T / S. `ph` is the caller's workspace. Shared by the range, TDoA and rigid-body
/// filters.
template <class Row>
bool gated_scalar_update(TrackVector& x, TrackMatrix& P, const Row& g, double nu, double variance,
                         double gate2, TrackVector& ph) {
  const auto k = g.size();
  ph.noalias() = P.leftCols(k) * g;
  const double s = g.dot(ph.head(k)) + variance;
  if (gate2 > 0 && nu * nu > gate2 * s) return false;
  x.noalias() += (nu / s) * ph;
  P.noalias() -= (1.0 / s) * ph * ph.transpose();
  return true;
}

/// The sequential update of one epoch, shared by the trackers: each of `count` measurements
/// scored by its normalised innovation nu^2 / S at the prediction, then applied most
/// consistent first through gated_scalar_update (step.used / step.rejected count them), P
/// symmetrised at the end. linearize(i, h) sets h and the row `g` at the current state
/// (false: the measurement has no direction, rejected); value(i) is the measurement;
/// outcome(i, used) hears each one's fate.
template <class Linearize, class Value, class Row, class Outcome>
void sequential_gated_updates(TrackState& state, std::size_t count, Linearize&& linearize, Value&& value,
                              Row& g, double variance, double gate2, TrackVector& ph,
                              std::vector<std::pair<double, int>>& order, TrackStep& step,
                              Outcome&& outcome) {
  order.clear();
  for (std::size_t i = 0; i < count; ++i) {
    double h = 0;
    if (!linearize(i, h)) {
      order.emplace_back(0.0, static_cast<int>(i));
      continue;
    }
    const auto k = g.size();
    const double s = g.dot(state.P.topLeftCorner(k, k) * g) + variance;
    const double nu = value(i) - h;
    order.emplace_back(nu * nu / s, static_cast<int>(i));
  }
  std::sort(order.begin(), order.end());
  for (const auto& [score, i] : order) {
    const auto index = static_cast<std::size_t>(i);
    double h = 0;
    const bool used = linearize(index, h) &&
                      gated_scalar_update(state.x, state.P, g, value(index) - h, variance, gate2, ph);
    ++(used ? step.used : step.rejected);
    outcome(index, used);
  }
  state.P = 0.5 * (state.P + state.P.transpose()).eval();
}
template <class Linearize, class Value, class Row>
void sequential_gated_updates(TrackState& state, std::size_t count, Linearize&& linearize, Value&& value,
                              Row& g, double variance, double gate2, TrackVector& ph,
                              std::vector<std::pair<double, int>>& order, TrackStep& step) {
  sequential_gated_updates(state, count, linearize, value, g, variance, gate2, ph, order, step,
                           [](std::size_t, bool) {});
}

/// After an epoch's update: counts it as lost (at least `enough` measurements, more of them
/// rejected than used) or found (one used); true when restart_after lost epochs in a row say
/// the track should restart from a fix.
bool lost_track(TrackState& state, const TrackStep& step, int enough, int restart_after);

/// Rauch-Tung-Striebel fixed-interval smoothing of one tag's steps in time order. A started
/// or restarted step begins a new segment (nothing flows across it); waiting steps are
/// skipped. smoothed[k] / smoothed_cov[k] for each step (waiting ones left as filtered).
void rts_smooth(std::span<const TrackStep> steps, std::vector<TrackVector>& smoothed,
                std::vector<TrackMatrix>& smoothed_cov);

/// Seeded NLOS injection for tests and measurements: each range, with probability
/// `fraction`, gets an extra U[min_extra, max_extra) metres (a non-line-of-sight path is
/// longer, never shorter). The draws depend only on the seed and the order of the calls.
struct NlosInjection {
  double fraction = 0.0;
  double min_extra = 0.5, max_extra = 3.0;
  std::uint64_t seed = 1;
  /// Throws InvalidInput ("NLOS fraction", "NLOS extra range") out of bounds.
  void validate() const;
};

class NlosInjector {
 public:
  explicit NlosInjector(const NlosInjection& injection);
  /// Adds the extra length to the chosen ranges in place; returns how many were changed.
  int apply(std::span<RangeMeasurement> measurements);
  std::uint64_t injected() const { return injected_; }

 private:
  NlosInjection injection_;
  Rng rng_;
  std::uint64_t injected_ = 0;
};

}  // namespace dcoupling
