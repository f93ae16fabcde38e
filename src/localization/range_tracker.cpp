#include "dcoupling/localization/range_tracker.hpp"
#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <bit>
#include <cmath>
#include <stdexcept>

namespace dcoupling {

LocalizerOptions starting_fix_options(const TrackerOptions& o) {
  LocalizerOptions l;
  l.dimension = o.dimension;
  l.tag_height = o.tag_height;
  l.refine = true;
  l.robust = true;
  l.robust_threshold = o.robust_threshold;
  l.min_flatness = o.min_flatness;
  l.default_range_sigma = o.range_sigma;
  return l;
}

void start_track(TrackState& state, double t, const SolvedPosition& position,
                 const PositionCovariance& covariance, double speed_sigma, int used, int rejected,
                 TrackStep& step) {
  const auto n = position.size();
  state.started = true;
  state.t = t;
  state.lost_epochs = 0;
  state.has_heading = false;
  state.x = TrackVector::Zero(2 * n);
  state.x.head(n) = position;
  state.P = TrackMatrix::Zero(2 * n, 2 * n);
  state.P.topLeftCorner(n, n) = covariance;
  state.P.bottomRightCorner(n, n).diagonal().setConstant(speed_sigma * speed_sigma);
  step.dt = 0;
  step.predicted = step.filtered = state.x;
  step.predicted_cov = step.filtered_cov = state.P;
  step.used = used;
  step.rejected = rejected;
}

namespace {

void check_finite_positive(const char* name, double value, bool allow_zero) {
  if (!std::isfinite(value) || value < 0 || (!allow_zero && value == 0))
    throw InvalidInput(name, std::string("a finite number ") + (allow_zero ? ">= 0" : "> 0"),
                       value_text(value));
}

}  // namespace

const char* to_string(TrackStatus status) {
  switch (status) {
    case TrackStatus::waiting: return "waiting";
    case TrackStatus::started: return "started";
    case TrackStatus::restarted: return "restarted";
    case TrackStatus::updated: return "updated";
  }
  return "unknown";
}

void TrackerOptions::validate(int anchor_count, int anchor_dimension) const {
  check_finite_positive("process noise", process_noise, true);
  check_finite_positive("range sigma", range_sigma, false);
  check_finite_positive("gate", gate, true);
  check_finite_positive("initial speed sigma", initial_speed_sigma, false);
  check_finite_positive("pattern min speed", pattern_min_speed, true);
  if (restart_after < 1) throw InvalidInput("restart after", ">= 1 epochs", value_text(restart_after));
  starting_fix_options(*this).validate(anchor_count, anchor_dimension);
}

RangeTracker::RangeTracker(Eigen::MatrixXd anchors, TrackerOptions options)
    : options_(std::move(options)), localizer_(std::move(anchors), starting_fix_options(options_)) {
  options_.validate(localizer_.anchor_count(), static_cast<int>(localizer_.anchors().rows()));
  const int n = localizer_.solve_dimension();
  solve_anchors_ = localizer_.anchors().topRows(n);
  height_offset_ = Eigen::VectorXd::Zero(localizer_.anchor_count());
  if (options_.tag_height)
    height_offset_ = localizer_.anchors().row(2).transpose().array() - *options_.tag_height;
  order_.reserve(static_cast<std::size_t>(localizer_.anchor_count()));
}

void RangeTracker::start(TrackState& state, double t, const LocateResult& fix, TrackStep& step) const {
  start_track(state, t, fix.refined, fix.refined_covariance, options_.initial_speed_sigma, fix.anchors_used,
              fix.rejected, step);
}

TrackStep RangeTracker::update(TrackState& state, double t, std::span<const RangeMeasurement> measurements,
                               const BearingPattern* pattern) {
  TrackStep step;
  step.t = t;
  const int n = solve_dimension();
  if (!state.started) {
    const LocateResult fix = localizer_.locate(measurements);  // also checks the contract
    if (fix.status != LocateStatus::located) {
      step.status = TrackStatus::waiting;
      step.locate_status = fix.status;
      return step;
    }
    start(state, t, fix, step);
    step.status = TrackStatus::started;
    return step;
  }
  measured_anchor_mask(measurements, anchor_count());  // validates the ranges: throws on a bad index or range

  const double dt = std::max(0.0, t - state.t);
  predict_constant_velocity(state, dt, options_.process_noise);
  TrackVector& x = state.x;
  TrackMatrix& P = state.P;
  step.dt = dt;
  step.predicted = x;
  step.predicted_cov = P;

  const double variance = options_.range_sigma * options_.range_sigma;
  const double gate2 = options_.gate * options_.gate;
  // The heading for the bearing pattern: the predicted velocity's, else the held one.
  bool use_pattern = false;
  if (pattern) {
    const double vx = x[n], vy = x[n + 1], speed = std::hypot(vx, vy);
    if (speed > options_.pattern_min_speed && speed > 0) {
      state.has_heading = true;
      state.heading_x = vx / speed;
      state.heading_y = vy / speed;
    } else if (!options_.pattern_hold_heading) {
      state.has_heading = false;
    }
    use_pattern = state.has_heading;
  }
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3, 1> u(n);
  TrackVector ph(2 * n);
  // h(p) = sqrt(|p - a|^2 + dz^2) (+ e(b) with the pattern), H = [u^T, 0], u = dh/dp =
  // (p - a) / rho (+ de/db db/dp). Returns false at the anchor.
  const auto linearize = [&](std::size_t i, double& h) {
    const int a = measurements[i].anchor;
    const double dz = height_offset_[a];
    u = x.head(n) - solve_anchors_.col(a);
    h = std::sqrt(u.squaredNorm() + dz * dz);
    if (!(h > 1e-9)) return false;
    u /= h;
    if (use_pattern) {
      const double wx = solve_anchors_(0, a) - x[0], wy = solve_anchors_(1, a) - x[1];
      if (std::hypot(wx, wy) > 1e-9)
        add_bearing_pattern(*pattern, wx, wy, state.heading_x, state.heading_y, options_.pattern_jacobian, h,
                            u[0], u[1]);
    }
    return true;
  };
  sequential_gated_updates(
      state, measurements.size(), linearize, [&](std::size_t i) { return measurements[i].range; }, u,
      variance, gate2, ph, order_, step);
  state.t = std::max(state.t, t);

  step.status = TrackStatus::updated;
  if (lost_track(state, step, n + 1, options_.restart_after)) {
    const LocateResult fix = localizer_.locate(measurements);
    if (fix.status == LocateStatus::located) {
      start(state, t, fix, step);
      step.status = TrackStatus::restarted;
      return step;
    }
  }
  step.filtered = x;
  step.filtered_cov = P;
  return step;
}

void predict_constant_velocity(TrackState& state, double dt, double q) {
  const double densities[3] = {q, q, q};
  predict_constant_velocity(state, dt,
                            std::span<const double>(densities, static_cast<std::size_t>(state.x.size() / 2)));
}

void predict_constant_velocity(TrackState& state, double dt, std::span<const double> q) {
  const auto n = state.x.size() / 2;
  TrackVector& x = state.x;
  TrackMatrix& P = state.P;
  x.head(n) += dt * x.tail(n);
  // F P F^T with F = [I, dt I; 0, I], by blocks.
  P.topLeftCorner(n, n) +=
      dt * (P.topRightCorner(n, n) + P.bottomLeftCorner(n, n)) + dt * dt * P.bottomRightCorner(n, n);
  P.topRightCorner(n, n) += dt * P.bottomRightCorner(n, n);
  P.bottomLeftCorner(n, n) = P.topRightCorner(n, n).transpose();
  for (Eigen::Index i = 0; i < n; ++i) {
    const double qi = q[static_cast<std::size_t>(i)];
    P(i, i) += qi * dt * dt * dt / 3.0;
    P(i, n + i) += qi * dt * dt / 2.0;
    P(n + i, i) += qi * dt * dt / 2.0;
    P(n + i, n + i) += qi * dt;
  }
}

void add_bearing_pattern(const BearingPattern& pattern, double wx, double wy, double heading_x,
                         double heading_y, bool jacobian, double& h, double& gx, double& gy) {
  // b = angle(w) - heading.
  const double horizontal = std::hypot(wx, wy);
  double cos_b = 0, sin_b = 0;
  BearingPattern::bearing(wx / horizontal, wy / horizontal, heading_x, heading_y, cos_b, sin_b);
  h += pattern.at(cos_b, sin_b);
  if (!jacobian) return;
  const auto& c = pattern.coefficients;
  const double de_db = -c[0] * sin_b + c[1] * cos_b - 2 * c[2] * (2 * sin_b * cos_b) +
                       2 * c[3] * (cos_b * cos_b - sin_b * sin_b);
  const double scale = de_db / (horizontal * horizontal);
  gx += scale * wy;
  gy -= scale * wx;
}

bool lost_track(TrackState& state, const TrackStep& step, int enough, int restart_after) {
  if (step.used + step.rejected >= enough && step.rejected > step.used)
    ++state.lost_epochs;
  else if (step.used > 0)
    state.lost_epochs = 0;
  return state.lost_epochs >= restart_after;
}

void rts_smooth(std::span<const TrackStep> steps, std::vector<TrackVector>& smoothed,
                std::vector<TrackMatrix>& smoothed_cov) {
  smoothed.resize(steps.size());
  smoothed_cov.resize(steps.size());
  for (std::size_t k = 0; k < steps.size(); ++k) {
    smoothed[k] = steps[k].filtered;
    smoothed_cov[k] = steps[k].filtered_cov;
  }
  for (std::size_t k = steps.size(); k-- > 1;) {
    const TrackStep& next = steps[k];
    const TrackStep& here = steps[k - 1];
    if (next.status != TrackStatus::updated || here.status == TrackStatus::waiting) continue;
    const auto dim = here.filtered.size();
    const auto n = dim / 2;
    TrackMatrix F = TrackMatrix::Identity(dim, dim);
    F.topRightCorner(n, n).diagonal().setConstant(next.dt);
    // C = P_f F^T P_pred^-1, so C^T = P_pred^-1 F P_f (both covariances symmetric).
    const Eigen::LDLT<TrackMatrix> ldlt(next.predicted_cov);
    if (ldlt.info() != Eigen::Success) continue;
    const TrackMatrix gain = ldlt.solve(F * here.filtered_cov).transpose();
    smoothed[k - 1] = here.filtered + gain * (smoothed[k] - next.predicted);
    smoothed_cov[k - 1] =
        here.filtered_cov + gain * (smoothed_cov[k] - next.predicted_cov) * gain.transpose();
    smoothed_cov[k - 1] = 0.5 * (smoothed_cov[k - 1] + smoothed_cov[k - 1].transpose()).eval();
  }
}

void NlosInjection::validate() const {
  if (!(fraction >= 0 && fraction <= 1))
    throw InvalidInput("NLOS fraction", "a number in [0, 1]", value_text(fraction));
  if (!(std::isfinite(min_extra) && std::isfinite(max_extra) && min_extra >= 0 && max_extra >= min_extra))
    throw InvalidInput("NLOS extra range", "0 <= min <= max (metres)",
                       value_text(min_extra) + ":" + value_text(max_extra));
}

NlosInjector::NlosInjector(const NlosInjection& injection)
    : injection_(injection), rng_(injection.seed, {0x4E4C4F53}) {
  injection_.validate();
}

int NlosInjector::apply(std::span<RangeMeasurement> measurements) {
  int changed = 0;
  for (RangeMeasurement& m : measurements) {
    // Two draws per range whatever the outcome, so the choice of one range does not shift the others'.
    const double pick = rng_.uniform01();
    const double extra = rng_.uniform(injection_.min_extra, injection_.max_extra);
    if (pick < injection_.fraction) {
      m.range += extra;
      ++changed;
    }
  }
  injected_ += static_cast<std::uint64_t>(changed);
  return changed;
}

}  // namespace dcoupling
