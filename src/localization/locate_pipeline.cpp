// Locator: the pipeline of `dcoupling locate` and Python's locate over assembled epochs (bias,
// NLOS injection, single-epoch fixes or tracking, smoothing, statistics).
#include "dcoupling/localization/locate_pipeline.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <bit>
#include <cmath>
#include <deque>
#include <string>
#include <unordered_map>

#include "dcoupling/core/invalid_input.hpp"

namespace dcoupling {
namespace {

// 95 % quantile of chi-square with n degrees of freedom.
double nees_bound_95(int n) { return n == 2 ? 5.991464547107979 : 7.814727903251178; }

}  // namespace

bool LocateStatistics::looks_uncalibrated() const {
  return mode != "single" && !bias && innovation_count > 0 && innovation_mean > kUncalibratedInnovation;
}

std::uint64_t LocateStatistics::skipped() const {
  std::uint64_t n = 0;
  for (const auto& [reason, count] : skipped_by_reason) n += count;
  return n;
}

/// Each (epoch, tag) gets its bias subtracted, optional NLOS injected, and a single-epoch
/// fix or a tracker update; smoothing waits for finish().
class Locator::Impl {
  // Smoothing: a record waiting for its smoothed state, and a track step with its records.
  struct Kept {
    double t;
    std::int64_t epoch;
    int tag;
    bool has_truth;
    Eigen::Vector3d truth;
    int rejected;
    std::uint64_t seq;  ///< input order
  };
  struct Pending {
    TrackStep step;
    std::vector<Kept> records;
  };

 public:
  Impl(const Eigen::MatrixXd& anchors, const LocateSettings& settings, int truth_dimension,
       LocateEvents events)
      : settings_(settings), events_(std::move(events)), localizer_(anchors, settings.localizer) {
    const bool track = settings.track || settings.smooth;
    if (track) {
      const TrackerOptions options = settings.tracker_options();
      if (settings.tdoa && settings.rigid_body) throw InvalidInput("rigid body", "ranges", "TDoA");
      if (settings.tdoa)
        tdoa_tracker_.emplace(anchors, options);
      else if (settings.rigid_body)
        body_tracker_.emplace(anchors, *settings.rigid_body, options);
      else
        tracker_.emplace(anchors, options);
    } else if (settings.tdoa) {
      tdoa_localizer_.emplace(anchors, settings.tdoa_options());
    }
    if (settings.tdoa && settings.bias)
      throw InvalidInput("bias", "ranges (a bias table is per anchor and tag)", "TDoA");
    n_ = localizer_.solve_dimension();
    refine_ = settings.localizer.refine && !track;
    anchor_count_ = static_cast<int>(anchors.cols());
    solve_anchors_ = anchors.topRows(n_);
    height_offset_ = Eigen::VectorXd::Zero(anchors.cols());
    if (settings.localizer.tag_height)
      height_offset_ = anchors.row(2).transpose().array() - *settings.localizer.tag_height;
    nees_bound_ = nees_bound_95(n_);
    corrected_.reserve(static_cast<std::size_t>(anchor_count_));
    if (settings.nlos) {
      if (settings.tdoa)
        tdoa_injector_.emplace(*settings.nlos);
      else
        injector_.emplace(*settings.nlos);
    }
    LocateStatistics& s = stats_;
    s.anchors = anchor_count_;
    s.dimension = n_;
    s.tag_height = settings.localizer.tag_height;
    s.refine = refine_;
    s.bias = settings.bias != nullptr;
    s.pattern_tags = settings.bias ? settings.bias->pattern_count() : 0;
    s.pattern_applied = s.pattern_tags > 0 && track;
    s.has_error = truth_dimension >= n_;
    s.mode = settings.smooth ? "smooth" : track ? "track" : "single";
    s.tdoa = settings.tdoa;
    s.smooth_covariance = settings.smooth_covariance;
    s.smooth_lag = settings.smooth_lag;
    s.robust = settings.localizer.robust;
    s.nlos = settings.nlos;
    if (tracker_) s.tracker = tracker_->options();
    if (body_tracker_) {
      s.tracker = body_tracker_->options();
      s.rigid_body_tags = body_tracker_->body().count();
    }
    if (tdoa_tracker_) s.tracker = tdoa_tracker_->options();
  }

  int dimension() const { return n_; }
  const LocateStatistics& statistics() const { return stats_; }

  void add(const CompletedEpoch& epoch) {
    if (body_tracker_) {
      track_body(epoch);
      return;
    }
    for (const TagFix* fix : epoch.fixes) {
      ++stats_.fixes;
      if (settings_.tdoa) {
        tdoa_corrected_.assign(fix->tdoas.begin(), fix->tdoas.end());
        if (tdoa_injector_) tdoa_injector_->apply(tdoa_corrected_);
      } else {
        correct(*fix);
      }
      if (tracker_ || tdoa_tracker_)
        track(*fix, epoch.epoch);
      else if (tdoa_localizer_)
        locate_tdoa(*fix, epoch.epoch);
      else
        locate(*fix, epoch.epoch);
    }
  }

  const LocateStatistics& finish() {
    stats_.injected_nlos = injector_        ? injector_->injected()
                           : tdoa_injector_ ? tdoa_injector_->injected()
                                            : 0;
    if (refine_)
      for (std::size_t s = 1; s < refine_counts_.size(); ++s)
        if (refine_counts_[s])
          stats_.refine_status[to_string(static_cast<RefineStatus>(s))] = refine_counts_[s];
    if (settings_.smooth) smooth_and_emit();
    if (stats_.nees_count) {
      stats_.nees_inside_95 = static_cast<double>(nees_inside_) / static_cast<double>(stats_.nees_count);
      stats_.nees_mean = nees_sum_ / static_cast<double>(stats_.nees_count);
    }
    stats_.error = summarize_errors(std::move(errors_));
    stats_.error_linear = summarize_errors(std::move(errors_linear_));
    return stats_;
  }

 private:
  // The fix's ranges less the bias (a pair without one reported once), plus injection.
  void correct(const TagFix& fix) {
    corrected_.assign(fix.ranges.begin(), fix.ranges.end());
    if (settings_.bias) {
      for (const RangeMeasurement& m : corrected_) {
        if (settings_.bias->has(m.anchor, fix.tag)) continue;
        const auto index = static_cast<std::size_t>(fix.tag) * static_cast<std::size_t>(anchor_count_) +
                           static_cast<std::size_t>(m.anchor);
        if (index >= bias_reported_.size()) bias_reported_.resize(index + 1, 0);
        if (bias_reported_[index]) continue;
        bias_reported_[index] = 1;
        if (events_.missing_bias) events_.missing_bias(m.anchor, fix.tag);
      }
      stats_.clamped_ranges += static_cast<std::uint64_t>(settings_.bias->subtract(fix.tag, corrected_));
    }
    if (injector_) injector_->apply(corrected_);
  }

  void track(const TagFix& fix, std::int64_t epoch) {
    if (static_cast<std::size_t>(fix.tag) >= states_.size())
      states_.resize(static_cast<std::size_t>(fix.tag) + 1);
    TrackState& state = states_[static_cast<std::size_t>(fix.tag)];
    if (state.started && fix.t < state.t) {
      // The filter would take it as dt = 0 and shrink its covariance at the jump: a track
      // cannot run backwards, so the input is refused (the caller's event) or the track restarts.
      if (events_.time_backwards) events_.time_backwards(fix, epoch, state.t);
      state = TrackState{};
      ++stats_.track_resets;
    }
    const BearingPattern* pattern = settings_.bias ? settings_.bias->pattern(fix.tag) : nullptr;
    TrackStep step = tdoa_tracker_ ? tdoa_tracker_->update(state, fix.t, tdoa_corrected_)
                                   : tracker_->update(state, fix.t, corrected_, pattern);
    if (step.status == TrackStatus::waiting) {
      std::string why;
      if (tdoa_tracker_)
        why = std::string(tdoa_tracker_->last_fix().reason) + " to start a track";
      else
        why = step.locate_status == LocateStatus::too_few_anchors
                  ? too_few(static_cast<int>(corrected_.size())) + " to start a track"
                  : "degenerate anchors (see the anchors' geometry)";
      skipped(step.locate_status, fix, epoch, why);
      return;
    }
    ++stats_.located;
    if (step.status == TrackStatus::restarted) ++stats_.track_restarts;
    if (step.status == TrackStatus::updated && !tdoa_tracker_) add_innovations(step);
    if (settings_.smooth) {
      const int rejected = step.rejected;
      keep(fix.tag, std::move(step),
           {{fix.t, epoch, fix.tag, fix.has_truth, fix.truth, rejected, next_seq_++}});
      return;
    }
    emit_track(fix.t, epoch, fix.tag, step, fix.has_truth, fix.truth);
  }

  // All tags of the epoch into the platform's filter, then one record per tag.
  void track_body(const CompletedEpoch& epoch) {
    body_ranges_.clear();
    body_bounds_.clear();
    double t = 0;
    for (std::size_t i = 0; i < epoch.fixes.size(); ++i) {
      const TagFix& fix = *epoch.fixes[i];
      ++stats_.fixes;
      if (!settings_.rigid_body->offset(fix.tag))
        throw InvalidInput("rigid body", "every tag of the ranges on the body",
                           "tag " + value_text(fix.tag) + " in epoch " + value_text(epoch.epoch));
      correct(fix);
      body_bounds_.push_back(body_ranges_.size());
      body_ranges_.insert(body_ranges_.end(), corrected_.begin(), corrected_.end());
      t = i == 0 ? fix.t : std::min(t, fix.t);
    }
    body_bounds_.push_back(body_ranges_.size());
    if (epoch.fixes.empty()) return;
    body_tags_.clear();
    for (std::size_t i = 0; i < epoch.fixes.size(); ++i) {
      const int tag = epoch.fixes[i]->tag;
      body_tags_.push_back({tag,
                            std::span<const RangeMeasurement>(body_ranges_.data() + body_bounds_[i],
                                                              body_bounds_[i + 1] - body_bounds_[i]),
                            settings_.bias ? settings_.bias->pattern(tag) : nullptr});
    }
    if (body_state_.track.started && t < body_state_.track.t) {
      if (events_.time_backwards)
        events_.time_backwards(*epoch.fixes.front(), epoch.epoch, body_state_.track.t);
      body_state_ = RigidBodyState{};
      ++stats_.track_resets;
    }
    TrackStep step = body_tracker_->update(body_state_, t, body_tags_);
    if (step.status == TrackStatus::waiting) {
      for (const TagFix* fix : epoch.fixes)
        skipped(step.locate_status, *fix, epoch.epoch,
                "fewer than two tags of the rigid body located to start its track");
      return;
    }
    if (step.status == TrackStatus::restarted) ++stats_.track_restarts;
    const auto rejected = body_tracker_->rejected_by_tag();
    const auto rejected_of = [&](int tag) {
      return static_cast<std::size_t>(tag) < rejected.size() ? rejected[static_cast<std::size_t>(tag)] : 0;
    };
    if (settings_.smooth) {
      std::vector<Kept> records;
      for (const TagFix* fix : epoch.fixes) {
        ++stats_.located;
        records.push_back(
            {fix->t, epoch.epoch, fix->tag, fix->has_truth, fix->truth, rejected_of(fix->tag), next_seq_++});
      }
      keep(0, std::move(step), std::move(records));
      return;
    }
    for (const TagFix* fix : epoch.fixes) {
      ++stats_.located;
      emit_body(fix->t, epoch.epoch, fix->tag, step.filtered, step.filtered_cov, rejected_of(fix->tag),
                fix->has_truth, fix->truth);
    }
  }

  void emit_body(double t, std::int64_t epoch, int tag, const TrackVector& x, const TrackMatrix& P,
                 int rejected, bool has_truth, const Eigen::Vector3d& truth) {
    const BodyTagEstimate e = body_tracker_->tag_estimate(x, P, tag);
    set_record(t, epoch, tag, e.position, nullptr, &e.velocity, e.covariance, rejected,
               RobustVerdict::not_tested, 0, 0);
    emit(has_truth, truth);
  }

  void locate(const TagFix& fix, std::int64_t epoch) {
    const LocateResult result = localizer_.locate(corrected_);
    if (result.status != LocateStatus::located) {
      const std::string why = result.status == LocateStatus::too_few_anchors ? too_few(result.anchors_used)
                                                                             : std::string(result.reason);
      skipped(result.status, fix, epoch, why);
      return;
    }
    ++stats_.located;
    stats_.short_ranges += static_cast<std::uint64_t>(result.short_ranges);
    ++refine_counts_[static_cast<std::size_t>(result.refine_status)];
    set_record(fix.t, epoch, fix.tag, result.refined, refine_ ? &result.linear : nullptr, nullptr,
               result.refined_covariance, result.rejected, result.robust, result.used_mask,
               measured_anchor_mask(corrected_, anchor_count_));
    if (result.robust != RobustVerdict::not_tested) ++stats_.robust_verdicts[to_string(result.robust)];
    emit(fix.has_truth, fix.truth);
  }

  void locate_tdoa(const TagFix& fix, std::int64_t epoch) {
    const TdoaFix result = tdoa_localizer_->locate(tdoa_corrected_);
    if (result.status != LocateStatus::located) {
      skipped(result.status, fix, epoch,
              std::string(result.reason) + " (" +
                  value_text(std::popcount(tdoa_anchor_mask(tdoa_corrected_, anchor_count_))) +
                  " anchors in " + value_text(tdoa_corrected_.size()) + " differences)");
      return;
    }
    ++stats_.located;
    ++refine_counts_[static_cast<std::size_t>(result.refine_status)];
    set_record(fix.t, epoch, fix.tag, result.refined, refine_ ? &result.linear : nullptr, nullptr,
               result.covariance, result.rejected, result.robust, result.used_mask, 0);
    if (result.rejected_index >= 0) {
      record_.rejected_tdoa_a = tdoa_corrected_[static_cast<std::size_t>(result.rejected_index)].anchor_a;
      record_.rejected_tdoa_b = tdoa_corrected_[static_cast<std::size_t>(result.rejected_index)].anchor_b;
    }
    if (result.robust != RobustVerdict::not_tested) ++stats_.robust_verdicts[to_string(result.robust)];
    emit(fix.has_truth, fix.truth);
  }

  void emit_track(double t, std::int64_t epoch, int tag, const TrackStep& step, bool has_truth,
                  const Eigen::Vector3d& truth) {
    const SolvedPosition velocity = step.filtered.tail(n_);
    set_record(t, epoch, tag, step.filtered.head(n_), nullptr, &velocity,
               step.filtered_cov.topLeftCorner(n_, n_), step.rejected, RobustVerdict::not_tested, 0, 0);
    emit(has_truth, truth);
  }

  // record_ for one fix: what every kind of fix sets (x_linear / velocity empty when null; the
  // rejected TDoA pair cleared).
  void set_record(double t, std::int64_t epoch, int tag, const SolvedPosition& x,
                  const SolvedPosition* x_linear, const SolvedPosition* velocity,
                  const PositionCovariance& cov, int rejected, RobustVerdict robust, std::uint64_t used_mask,
                  std::uint64_t measured_mask) {
    record_.t = t;
    record_.epoch = epoch;
    record_.tag = tag;
    record_.x = x;
    if (x_linear)
      record_.x_linear = *x_linear;
    else
      record_.x_linear.resize(0);
    if (velocity)
      record_.velocity = *velocity;
    else
      record_.velocity.resize(0);
    record_.cov = cov;
    record_.rejected = rejected;
    record_.robust = robust;
    record_.used_mask = used_mask;
    record_.measured_mask = measured_mask;
    record_.rejected_tdoa_a = record_.rejected_tdoa_b = -1;
  }

  // Scores record_ against the truth (error, NEES) and hands it on.
  void emit(bool has_truth, const Eigen::Vector3d& truth) {
    stats_.rejected_ranges += static_cast<std::uint64_t>(record_.rejected);
    record_.has_truth = stats_.has_error && has_truth;
    if (record_.has_truth) {
      const SolvedPosition e = record_.x - truth.head(n_);
      record_.err = e.norm();
      errors_.push_back(record_.err);
      add_nees(e, record_.cov);
      if (refine_) {
        record_.err_linear = (record_.x_linear - truth.head(n_)).norm();
        errors_linear_.push_back(record_.err_linear);
      }
    }
    if (events_.record) events_.record(record_);
  }

  // The normalised innovations nu^2 / S of this update's ranges at the prediction (the
  // constant-bias model; the gate's statistic), averaged over those inside the gate: about 1
  // when the range model holds, several times that when the ranges carry biases the bias
  // table did not remove (the summary's hint to calibrate).
  void add_innovations(const TrackStep& step) {
    const double variance = settings_.tracker.range_sigma * settings_.tracker.range_sigma;
    const double gate2 = settings_.tracker.gate * settings_.tracker.gate;
    const SolvedPosition p = step.predicted.head(n_);
    const PositionCovariance P = step.predicted_cov.topLeftCorner(n_, n_);
    for (const RangeMeasurement& m : corrected_) {
      const SolvedPosition d = p - solve_anchors_.col(m.anchor);
      const double dz = height_offset_[m.anchor];
      const double rho = std::sqrt(d.squaredNorm() + dz * dz);
      if (!(rho > 1e-9)) continue;
      const SolvedPosition h = d / rho;
      const double nis = (m.range - rho) * (m.range - rho) / (h.dot(P * h) + variance);
      if (!std::isfinite(nis) || (gate2 > 0 && nis > gate2)) continue;
      ++stats_.innovation_count;
      innovation_sum_ += nis;
    }
    stats_.innovation_mean =
        innovation_sum_ / static_cast<double>(std::max<std::uint64_t>(1, stats_.innovation_count));
  }

  void add_nees(const SolvedPosition& e, const PositionCovariance& cov) {
    const Eigen::LDLT<PositionCovariance> ldlt(cov);
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return;
    const double nees = e.dot(ldlt.solve(e));
    if (!std::isfinite(nees)) return;
    ++stats_.nees_count;
    nees_sum_ += nees;
    if (nees <= nees_bound_) ++nees_inside_;
  }

  // Smoothing: each track's steps wait in its window (a tag's, or the rigid body's) with the
  // records they give. With smooth_lag, a step is smoothed and written once the track has a step
  // smooth_lag seconds later: a fixed-lag smoother, the RTS pass over the window from its newest
  // step (exactly the fixed-interval smoother of the track up to that step). Without, at finish().
  void keep(int track, TrackStep step, std::vector<Kept> records) {
    if (static_cast<std::size_t>(track) >= windows_.size())
      windows_.resize(static_cast<std::size_t>(track) + 1);
    auto& window = windows_[static_cast<std::size_t>(track)];
    const double newest = step.t;
    window.push_back({std::move(step), std::move(records)});
    if (!settings_.smooth_lag) return;
    std::size_t ready = 0;
    while (ready < window.size() && window[ready].step.t <= newest - *settings_.smooth_lag) ++ready;
    if (ready == 0) return;
    std::vector<const Kept*> out;
    smooth_window(window, ready, out);
    for (const Kept* k : out) emit_smoothed(*k);
    window.erase(window.begin(), window.begin() + static_cast<std::ptrdiff_t>(ready));
  }

  // The RTS pass over `window`; the records of its first `count` steps get their smoothed state
  // (in `smoothed_x_` / `smoothed_cov_`, by record) and are appended to `out`.
  void smooth_window(const std::deque<Pending>& window, std::size_t count, std::vector<const Kept*>& out) {
    steps_.clear();
    for (const Pending& pending : window) steps_.push_back(pending.step);
    rts_smooth(steps_, smoothed_, smoothed_cov_step_);
    for (std::size_t i = 0; i < count; ++i)
      for (const Kept& k : window[i].records) {
        smoothed_x_[k.seq] = smoothed_[i];
        smoothed_cov_[k.seq] = settings_.smooth_covariance == SmoothCovariance::rts
                                   ? smoothed_cov_step_[i]
                                   : window[i].step.filtered_cov;
        out.push_back(&k);
      }
  }

  void emit_smoothed(const Kept& k) {
    const TrackVector x = smoothed_x_.at(k.seq);
    const TrackMatrix P = smoothed_cov_.at(k.seq);
    smoothed_x_.erase(k.seq);
    smoothed_cov_.erase(k.seq);
    if (body_tracker_) {
      emit_body(k.t, k.epoch, k.tag, x, P, k.rejected, k.has_truth, k.truth);
      return;
    }
    TrackStep step;
    step.filtered = x;
    step.filtered_cov = P;
    step.rejected = k.rejected;
    emit_track(k.t, k.epoch, k.tag, step, k.has_truth, k.truth);
  }

  // At the end of input: every window smoothed whole, the records in input order.
  void smooth_and_emit() {
    std::vector<const Kept*> out;
    for (const auto& window : windows_) smooth_window(window, window.size(), out);
    std::sort(out.begin(), out.end(), [](const Kept* a, const Kept* b) { return a->seq < b->seq; });
    for (const Kept* k : out) emit_smoothed(*k);
    windows_.clear();
  }

  std::string too_few(int used) const {
    return value_text(used) + " anchor(s) reported, a " + value_text(n_) + "-D solve needs at least " +
           value_text(n_ + 1);
  }

  void skipped(LocateStatus status, const TagFix& fix, std::int64_t epoch, const std::string& why) {
    ++stats_.skipped_by_reason[to_string(status)];
    if (events_.skipped) events_.skipped(fix, epoch, status, why);
  }

  const LocateSettings& settings_;
  LocateEvents events_;
  RangeLocalizer localizer_;
  std::optional<RangeTracker> tracker_;
  std::optional<RigidBodyTracker> body_tracker_;
  RigidBodyState body_state_;
  std::vector<RangeMeasurement> body_ranges_;
  std::vector<std::size_t> body_bounds_;
  std::vector<BodyTagRanges> body_tags_;
  std::optional<TdoaLocalizer> tdoa_localizer_;
  std::optional<TdoaTracker> tdoa_tracker_;
  std::optional<TdoaNlosInjector> tdoa_injector_;
  std::vector<TdoaMeasurement> tdoa_corrected_;
  int n_ = 0;
  bool refine_ = false;
  int anchor_count_ = 0;
  double nees_bound_ = 0;
  LocateStatistics stats_;
  std::optional<NlosInjector> injector_;
  std::vector<RangeMeasurement> corrected_;
  std::vector<char> bias_reported_;
  std::array<std::uint64_t, 4> refine_counts_{};
  FixRecord record_;
  std::vector<double> errors_, errors_linear_;
  double nees_sum_ = 0;
  std::uint64_t nees_inside_ = 0;
  double innovation_sum_ = 0;
  Eigen::MatrixXd solve_anchors_;
  Eigen::VectorXd height_offset_;
  // Tracking state per tag; with smoothing, every step is kept for the backward pass.
  std::vector<TrackState> states_;
  std::vector<std::deque<Pending>> windows_;  ///< per tag, or [0] the rigid body
  std::uint64_t next_seq_ = 0;
  std::vector<TrackStep> steps_;
  std::vector<TrackVector> smoothed_;
  std::vector<TrackMatrix> smoothed_cov_step_;
  std::unordered_map<std::uint64_t, TrackVector> smoothed_x_;
  std::unordered_map<std::uint64_t, TrackMatrix> smoothed_cov_;
};

Locator::Locator(const Eigen::MatrixXd& anchors, const LocateSettings& settings, int truth_dimension,
                 LocateEvents events)
    : impl_(std::make_unique<Impl>(anchors, settings, truth_dimension, std::move(events))) {}
Locator::~Locator() = default;
int Locator::dimension() const { return impl_->dimension(); }
void Locator::add(const CompletedEpoch& epoch) { impl_->add(epoch); }
const LocateStatistics& Locator::finish() { return impl_->finish(); }
const LocateStatistics& Locator::statistics() const { return impl_->statistics(); }

}  // namespace dcoupling
