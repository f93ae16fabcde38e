#include "dcoupling/io/localization_pipeline.hpp"
#include "dcoupling/io/detail/localization_json.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/estimation/distance_coupled_estimator.hpp"
#include "dcoupling/io/anchor_tables.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/localization/anchor_geometry.hpp"

namespace dcoupling::io {

const char* to_string(SmoothedCovariance c) { return c == SmoothedCovariance::rts ? "rts" : "filtered"; }

namespace {

void append_integer(std::string& out, std::int64_t value) {
  char buffer[24];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, result.ptr);
}

void append_coordinates(std::string& out, const SolvedPosition& x) {
  for (Eigen::Index k = 0; k < x.size(); ++k) {
    out += ',';
    append_number(out, x[k]);
  }
}

std::string position_header(int n, bool refine, bool velocity, bool error) {
  static const char* const names[3] = {"x", "y", "z"};
  std::string h = "t,epoch,tag_id";
  for (int k = 0; k < n; ++k) h += std::string(",") + names[k];
  if (refine)
    for (int k = 0; k < n; ++k) h += std::string(",") + names[k] + "_linear";
  if (velocity)
    for (int k = 0; k < n; ++k) h += std::string(",v") + names[k];
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j) h += std::string(",cov_") + names[i] + names[j];
  h += ",rejected";
  if (error) h += refine ? ",err,err_linear" : ",err";
  return h + "\n";
}

// 95 % quantile of chi-square with n degrees of freedom.
double chi2_95(int n) { return n == 2 ? 5.991464547107979 : 7.814727903251178; }

nlohmann::json statistics_json(const ErrorStatistics& s) {
  return {{"count", s.count}, {"mean", s.mean}, {"median", s.median},
          {"rmse", s.rmse},   {"p95", s.p95},   {"max", s.max}};
}

std::string counts_text(const std::map<std::string, std::uint64_t>& counts) {
  std::string s;
  for (const auto& [reason, n] : counts) s += (s.empty() ? "" : ", ") + reason + " " + std::to_string(n);
  return s;
}

std::string statistics_text(const ErrorStatistics& s) {
  std::ostringstream os;
  os.precision(4);
  os << "n " << s.count << ", mean " << s.mean << ", median " << s.median << ", rmse " << s.rmse << ", p95 "
     << s.p95 << ", max " << s.max;
  return os.str();
}

}  // namespace

std::uint64_t LocateSummary::skipped() const {
  std::uint64_t n = 0;
  for (const auto& [reason, count] : skipped_by_reason) n += count;
  return n;
}

namespace {

/// The output rows and what they add up to: CSV text (flushed in 64 KiB pieces), the error
/// and NEES statistics against the ground truth, the rejected-range count.
class FixRows {
 public:
  FixRows(int dimension, const IdIndex& tags, LocateSummary& summary, ByteSink& out, std::string header)
      : n_(dimension),
        tags_(tags),
        summary_(summary),
        out_(out),
        buffer_(std::move(header)),
        nees_bound_(chi2_95(dimension)) {}

  /// One row; velocity and linear may be null.
  template <class Position, class Velocity, class Covariance>
  void write(double t, std::int64_t epoch, int tag, const Position& x, const SolvedPosition* linear,
             const Velocity* velocity, const Covariance& cov, int rejected, bool has_truth,
             const Eigen::Vector3d& truth) {
    append_number(buffer_, t);
    buffer_ += ',';
    append_integer(buffer_, epoch);
    buffer_ += ',';
    buffer_ += tags_.id(tag);
    for (int k = 0; k < n_; ++k) {
      buffer_ += ',';
      append_number(buffer_, x[k]);
    }
    if (linear) append_coordinates(buffer_, *linear);
    if (velocity)
      for (int k = 0; k < n_; ++k) {
        buffer_ += ',';
        append_number(buffer_, (*velocity)[k]);
      }
    for (int i = 0; i < n_; ++i)
      for (int j = i; j < n_; ++j) {
        buffer_ += ',';
        append_number(buffer_, cov(i, j));
      }
    buffer_ += ',';
    append_integer(buffer_, rejected);
    summary_.rejected_ranges += static_cast<std::uint64_t>(rejected);
    if (summary_.has_error) {
      buffer_ += ',';
      if (has_truth) {
        Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3, 1> e(n_);
        for (int k = 0; k < n_; ++k) e[k] = x[k] - truth[k];
        const double err = e.norm();
        append_number(buffer_, err);
        errors_.push_back(err);
        add_nees(e, cov);
        if (linear) {
          const double err_linear = (*linear - truth.head(n_)).norm();
          buffer_ += ',';
          append_number(buffer_, err_linear);
          errors_linear_.push_back(err_linear);
        }
      } else if (linear) {
        buffer_ += ',';
      }
    }
    buffer_ += '\n';
  }

  void flush_if_large() {
    if (buffer_.size() >= (std::size_t{1} << 16)) flush();
  }
  void flush() {
    if (!buffer_.empty()) out_.write(buffer_);
    buffer_.clear();
  }
  /// Error and NEES statistics into the summary.
  void summarize() {
    if (summary_.nees_count) {
      summary_.nees_inside_95 = static_cast<double>(nees_inside_) / static_cast<double>(summary_.nees_count);
      summary_.nees_mean = nees_sum_ / static_cast<double>(summary_.nees_count);
    }
    summary_.error = summarize_errors(std::move(errors_));
    summary_.error_linear = summarize_errors(std::move(errors_linear_));
  }

 private:
  template <class Error, class Covariance>
  void add_nees(const Error& e, const Covariance& cov) {
    PositionCovariance c(n_, n_);
    for (int i = 0; i < n_; ++i)
      for (int j = 0; j < n_; ++j) c(i, j) = cov(i, j);
    const Eigen::LDLT<PositionCovariance> ldlt(c);
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return;
    const double nees = e.dot(ldlt.solve(e));
    if (!std::isfinite(nees)) return;
    ++summary_.nees_count;
    nees_sum_ += nees;
    if (nees <= nees_bound_) ++nees_inside_;
  }

  int n_;
  const IdIndex& tags_;
  LocateSummary& summary_;
  ByteSink& out_;
  std::string buffer_;
  double nees_bound_;
  std::vector<double> errors_, errors_linear_;
  double nees_sum_ = 0;
  std::uint64_t nees_inside_ = 0;
};

/// One run of `locate` over a ranges stream: each (epoch, tag) gets its bias subtracted,
/// optional NLOS injected, and a single-epoch fix or a tracker update; smoothing waits for
/// the end of input.
class LocateRun {
 public:
  LocateRun(const AnchorTable& anchors, IdIndex& tags, const LocateSettings& settings, const Warn& warn,
            LocateSummary& summary, FixRows& rows, RangeLocalizer& localizer, RangeTracker* tracker)
      : anchors_(anchors),
        tags_(tags),
        settings_(settings),
        warn_(warn),
        summary_(summary),
        rows_(rows),
        localizer_(localizer),
        tracker_(tracker),
        n_(localizer.solve_dimension()),
        refine_(settings.localizer.refine && tracker == nullptr) {
    corrected_.reserve(static_cast<std::size_t>(anchors.count()));
    if (settings.nlos) injector_.emplace(*settings.nlos);
  }

  void on_epoch(const CompletedEpoch& epoch) {
    for (const TagFix* fix : epoch.fixes) {
      ++summary_.fixes;
      correct(*fix);
      if (tracker_)
        track(*fix, epoch.epoch);
      else
        locate(*fix, epoch.epoch);
    }
    rows_.flush_if_large();
  }

  /// With smoothing: the backward pass per tag, then the rows in input order.
  void finish() {
    summary_.injected_nlos = injector_ ? injector_->injected() : 0;
    if (refine_)
      for (std::size_t s = 1; s < refine_counts_.size(); ++s)
        if (refine_counts_[s])
          summary_.refine_status[to_string(static_cast<RefineStatus>(s))] = refine_counts_[s];
    if (!settings_.smooth) return;
    std::vector<std::vector<std::size_t>> by_tag(states_.size());
    for (std::size_t i = 0; i < kept_.size(); ++i)
      by_tag[static_cast<std::size_t>(kept_[i].tag)].push_back(i);
    std::vector<TrackStep> steps;
    std::vector<TrackVector> smoothed;
    std::vector<TrackMatrix> smoothed_cov;
    for (const auto& indices : by_tag) {
      steps.clear();
      for (std::size_t i : indices) steps.push_back(kept_[i].step);
      rts_smooth(steps, smoothed, smoothed_cov);
      for (std::size_t j = 0; j < indices.size(); ++j) {
        kept_[indices[j]].step.filtered = smoothed[j];
        if (settings_.smoothed_covariance == SmoothedCovariance::rts)
          kept_[indices[j]].step.filtered_cov = smoothed_cov[j];
      }
    }
    for (const Kept& k : kept_) {
      const auto velocity = k.step.filtered.tail(n_);
      rows_.write(k.t, k.epoch, k.tag, k.step.filtered.head(n_), nullptr, &velocity,
                  k.step.filtered_cov.topLeftCorner(n_, n_), k.step.rejected, k.has_truth, k.truth);
      rows_.flush_if_large();
    }
  }

 private:
  // The fix's ranges less the bias (pairs without one warned about once), plus injection.
  void correct(const TagFix& fix) {
    corrected_.assign(fix.ranges.begin(), fix.ranges.end());
    if (settings_.bias) {
      for (const RangeMeasurement& m : corrected_) {
        if (settings_.bias->has(m.anchor, fix.tag)) continue;
        const auto index = static_cast<std::size_t>(fix.tag) * static_cast<std::size_t>(anchors_.count()) +
                           static_cast<std::size_t>(m.anchor);
        if (index >= bias_reported_.size()) bias_reported_.resize(index + 1, 0);
        if (bias_reported_[index]) continue;
        bias_reported_[index] = 1;
        const std::string pair =
            "anchor '" + anchors_.ids.id(m.anchor) + "', tag '" + tags_.id(fix.tag) + "'";
        summary_.pairs_without_bias.push_back(pair);
        if (warn_) warn_(settings_.bias_file + ": no bias for " + pair + "; its ranges are used uncorrected");
      }
      summary_.clamped_ranges += static_cast<std::uint64_t>(settings_.bias->subtract(fix.tag, corrected_));
    }
    if (injector_) injector_->apply(corrected_);
  }

  void track(const TagFix& fix, std::int64_t epoch) {
    if (static_cast<std::size_t>(fix.tag) >= states_.size())
      states_.resize(static_cast<std::size_t>(fix.tag) + 1);
    const BearingPattern* pattern = settings_.bias ? settings_.bias->pattern(fix.tag) : nullptr;
    TrackStep step = tracker_->update(states_[static_cast<std::size_t>(fix.tag)], fix.t, corrected_, pattern);
    if (step.status == TrackStatus::waiting) {
      const std::string why = step.locate_status == LocateStatus::too_few_anchors
                                  ? too_few(static_cast<int>(corrected_.size())) + " to start a track"
                                  : "degenerate anchors (see the anchors' geometry)";
      skipped(step.locate_status, fix, epoch, why);
      return;
    }
    ++summary_.located;
    if (step.status == TrackStatus::restarted) ++summary_.track_restarts;
    if (settings_.smooth) {
      kept_.push_back({fix.t, epoch, fix.tag, fix.has_truth, fix.truth, std::move(step)});
      return;
    }
    const auto velocity = step.filtered.tail(n_);
    rows_.write(fix.t, epoch, fix.tag, step.filtered.head(n_), nullptr, &velocity,
                step.filtered_cov.topLeftCorner(n_, n_), step.rejected, fix.has_truth, fix.truth);
  }

  void locate(const TagFix& fix, std::int64_t epoch) {
    const LocateResult result = localizer_.locate(corrected_);
    if (result.status != LocateStatus::located) {
      const std::string why = result.status == LocateStatus::too_few_anchors ? too_few(result.anchors_used)
                                                                             : std::string(result.reason);
      skipped(result.status, fix, epoch, why);
      return;
    }
    ++summary_.located;
    summary_.short_ranges += static_cast<std::uint64_t>(result.short_ranges);
    ++refine_counts_[static_cast<std::size_t>(result.refine_status)];
    const SolvedPosition* no_velocity = nullptr;
    rows_.write(fix.t, epoch, fix.tag, result.refined, refine_ ? &result.linear : nullptr, no_velocity,
                result.refined_covariance, result.rejected, fix.has_truth, fix.truth);
  }

  std::string too_few(int used) const {
    return std::to_string(used) + " anchor(s) reported, a " + std::to_string(n_) +
           "-D solve needs at least " + std::to_string(n_ + 1);
  }

  void skipped(LocateStatus status, const TagFix& fix, std::int64_t epoch, const std::string& why) {
    ++summary_.skipped_by_reason[to_string(status)];
    if (warn_ && skip_warnings_++ < settings_.max_warnings)
      warn_(summary_.ranges_file + ":" + std::to_string(fix.line) + ": epoch " + std::to_string(epoch) +
            ", tag '" + tags_.id(fix.tag) + "' skipped: " + why);
  }

  const AnchorTable& anchors_;
  IdIndex& tags_;
  const LocateSettings& settings_;
  const Warn& warn_;
  LocateSummary& summary_;
  FixRows& rows_;
  RangeLocalizer& localizer_;
  RangeTracker* tracker_;
  int n_;
  bool refine_;
  std::optional<NlosInjector> injector_;
  std::vector<RangeMeasurement> corrected_;
  std::vector<char> bias_reported_;
  std::array<std::uint64_t, 4> refine_counts_{};
  std::size_t skip_warnings_ = 0;
  // Tracking state per tag; with smoothing, every step is kept for the backward pass.
  std::vector<TrackState> states_;
  struct Kept {
    double t;
    std::int64_t epoch;
    int tag;
    bool has_truth;
    Eigen::Vector3d truth;
    TrackStep step;
  };
  std::vector<Kept> kept_;
};

}  // namespace

namespace {

void check_anchor_geometry(const AnchorTable& anchors, const LocalizerOptions& options,
                           const LocateOptionNames& names) {
  const int solve_dimension = options.dimension == 0 ? anchors.dimension() : options.dimension;
  // A 2-D solve on 3-D anchors drops z: anchors distinct in space may coincide in the plane.
  // Named here by their ids and both coordinates, since the estimator sees only the projection.
  if (anchors.dimension() == 3 && solve_dimension == 2) {
    const Eigen::MatrixXd plane = anchors.positions.topRows(2);
    const double extent = (plane.rowwise().maxCoeff() - plane.rowwise().minCoeff()).norm();
    const double relative = EstimatorOptions{}.repeated_anchor_tolerance;
    const double tolerance = relative * std::max(extent, 1e-300);
    auto six_digits = [](double v) {
      char text[32];
      std::snprintf(text, sizeof text, "%.6g", v);
      return std::string(text);
    };
    auto point = [](const Eigen::VectorXd& v) {
      std::string s = "(";
      for (Eigen::Index r = 0; r < v.size(); ++r) s += (r ? ", " : "") + format_number(v[r]);
      return s + ")";
    };
    const std::string height_flag(names.height),
        flag = height_flag.substr(0, height_flag.find_first_of(" ="));
    const std::string dimension_flag(names.dimension);
    for (int i = 0; i < anchors.count(); ++i)
      for (int j = i + 1; j < anchors.count(); ++j)
        if ((plane.col(i) - plane.col(j)).norm() <= tolerance)
          throw std::invalid_argument(
              anchors.file + ": anchors '" + anchors.ids.id(i) + "' " + point(anchors.positions.col(i)) +
              " and '" + anchors.ids.id(j) + "' " + point(anchors.positions.col(j)) +
              ": expected anchors distinct in the x-y plane " +
              (options.tag_height ? "(" + flag + " solves x, y from horizontal ranges)"
                                  : "(" + dimension_flag + " drops z)") +
              ", got the same projection " + point(plane.col(i)) + ", closer than the tolerance " +
              six_digits(tolerance) + " (" + format_number(relative) + " x the projected anchors' extent)");
  }
  try {
    const RangeLocalizer probe(anchors.positions, options);
  } catch (const std::invalid_argument& e) {
    std::string message = anchors.file + ": " + e.what();
    if (anchors.dimension() == 3 && solve_dimension == 3 &&
        is_degenerate(analyze_anchor_geometry(anchors.positions), options.min_flatness))
      message += std::string(". A free 3-D solve is ill-posed here: give the tag height with ") +
                 names.height +
                 " to solve x, y in the plane from horizontal ranges sqrt(r^2 - (z_a - Z)^2), or " +
                 names.dimension + " to take the ranges as horizontal";
    throw std::invalid_argument(message);
  }
}

}  // namespace

LocateSettings locate_settings(const LocateRequest& request, const AnchorTable& anchors,
                               const LocateOptionNames& names) {
  LocateSettings settings;
  settings.localizer.dimension = request.height && request.dimension == 0 ? 2 : request.dimension;
  settings.localizer.tag_height = request.height;
  settings.localizer.refine = request.refine;
  settings.localizer.min_flatness = request.min_flatness;
  settings.localizer.robust = request.robust;
  settings.localizer.robust_threshold = request.robust_threshold;
  settings.track = request.track || request.smooth;
  settings.smooth = request.smooth;
  settings.smoothed_covariance = request.smoothed_covariance;
  settings.tracker.process_noise = request.process_noise;
  settings.tracker.gate = request.gate;
  settings.tracker.robust_threshold = request.robust_threshold;
  settings.tracker.pattern_min_speed = request.pattern_min_speed;
  settings.tracker.pattern_hold_heading = request.pattern_hold_heading;
  settings.tracker.pattern_jacobian = request.pattern_jacobian;
  if (request.range_sigma) {
    settings.localizer.default_range_sigma = *request.range_sigma;
    settings.tracker.range_sigma = *request.range_sigma;
  }
  if (request.nlos) {
    try {
      request.nlos->validate();
    } catch (const InvalidInput& e) {
      throw std::invalid_argument(std::string(names.inject_nlos) + ": " + e.what());
    }
    settings.nlos = request.nlos;
  }
  if (settings.track) {
    TrackerOptions probe = settings.tracker;
    probe.dimension = settings.localizer.dimension;
    probe.tag_height = settings.localizer.tag_height;
    probe.validate(anchors.count(), anchors.dimension());
  }
  check_anchor_geometry(anchors, settings.localizer, names);
  return settings;
}

LocateSummary locate_stream(const AnchorTable& anchors, IdIndex& tags, const LocateSettings& settings,
                            CsvScanner& ranges, ByteSink& out, BadRowPolicy& policy, const Warn& warn) {
  RangeLocalizer localizer(anchors.positions, settings.localizer);
  const bool track = settings.track || settings.smooth;
  std::optional<RangeTracker> tracker;
  if (track) {
    TrackerOptions options = settings.tracker;
    options.dimension = settings.localizer.dimension;
    options.tag_height = settings.localizer.tag_height;
    options.min_flatness = settings.localizer.min_flatness;
    tracker.emplace(anchors.positions, options);
  }
  RangesReader reader(ranges, anchors, tags, policy);
  const RangeColumns columns = reader.columns();
  const int n = localizer.solve_dimension();
  const bool refine = settings.localizer.refine && !track;

  LocateSummary summary;
  summary.ranges_file = ranges.file_name();
  summary.anchors = anchors.count();
  summary.dimension = n;
  summary.tag_height = settings.localizer.tag_height;
  summary.refine = refine;
  summary.bias = settings.bias != nullptr;
  summary.pattern_tags = settings.bias ? settings.bias->pattern_count() : 0;
  summary.pattern_applied = summary.pattern_tags > 0 && track;
  summary.has_error = columns.truth && (n == 2 || columns.truth_z);
  if (columns.truth && !summary.has_error)
    summary.error_note = "the ground truth has no gt_z: no error for a 3-D solve";
  summary.mode = settings.smooth ? "smooth" : track ? "track" : "single";
  summary.smoothed_covariance = settings.smoothed_covariance;
  summary.robust = settings.localizer.robust;
  summary.nlos = settings.nlos;
  if (track) summary.tracker = tracker->options();

  FixRows rows(n, tags, summary, out, position_header(n, refine, track, summary.has_error));
  ranges.set_before_read([&] { rows.flush(); });
  LocateRun run(anchors, tags, settings, warn, summary, rows, localizer, tracker ? &*tracker : nullptr);
  EpochAssembler assembler(anchors, tags, columns.epoch, ranges.file_name(), policy, settings.window,
                           [&](const CompletedEpoch& epoch) { run.on_epoch(epoch); });
  try {
    RangeRow row;
    while (reader.next(row)) assembler.add(row);
    assembler.finish();
  } catch (...) {
    rows.flush();  // what was complete before the error, as a live pipe would have seen it
    throw;
  }
  run.finish();
  rows.flush();
  rows.summarize();

  summary.bytes = ranges.bytes_read();
  summary.rows_read = reader.rows_read();
  summary.bad_rows = policy.skipped();
  for (const auto& [reason, count] : policy.by_reason()) summary.bad_rows_by_reason[reason] = count;
  summary.rows_outside_window = assembler.rows_outside_window();
  summary.epochs = assembler.epochs_seen();
  summary.epochs_outside_window = assembler.epochs_outside_window();
  return summary;
}

nlohmann::json to_json(const LocateSummary& s) {
  nlohmann::json j;
  j["ranges"] = s.ranges_file;
  j["anchors"] = s.anchors;
  j["dimension"] = s.dimension;
  j["tag_height"] = s.tag_height ? nlohmann::json(*s.tag_height) : nlohmann::json(nullptr);
  j["refine"] = s.refine;
  j["bias"] = s.bias;
  j["bytes"] = s.bytes;
  j["rows"] = {{"read", s.rows_read},
               {"bad_skipped", s.bad_rows},
               {"bad_by_reason", s.bad_rows_by_reason},
               {"outside_window", s.rows_outside_window}};
  j["epochs"] = {{"in_window", s.epochs}, {"outside_window", s.epochs_outside_window}};
  j["fixes"] = {{"total", s.fixes},
                {"located", s.located},
                {"skipped", s.skipped()},
                {"skipped_by_reason", s.skipped_by_reason}};
  j["short_ranges"] = s.short_ranges;
  j["clamped_ranges"] = s.clamped_ranges;
  j["pairs_without_bias"] = s.pairs_without_bias;
  if (s.pattern_tags)
    j["bearing_pattern"] = {{"tags", s.pattern_tags},
                            {"applied", s.pattern_applied},
                            {"min_speed", s.tracker.pattern_min_speed},
                            {"below_min_speed", s.tracker.pattern_hold_heading ? "hold" : "off"}};
  if (s.refine) j["refine_status"] = s.refine_status;
  j["error"] = s.has_error ? statistics_json(s.error) : nlohmann::json(nullptr);
  if (s.refine) j["error_linear"] = s.has_error ? statistics_json(s.error_linear) : nlohmann::json(nullptr);
  if (!s.error_note.empty()) j["error_note"] = s.error_note;
  j["mode"] = s.mode;
  j["robust"] = s.robust;
  j["rejected_ranges"] = s.rejected_ranges;
  if (s.mode != "single")
    j["tracker"] = {{"process_noise", s.tracker.process_noise},
                    {"range_sigma", s.tracker.range_sigma},
                    {"gate", s.tracker.gate},
                    {"restarts", s.track_restarts}};
  if (s.mode == "smooth") j["smoothed_covariance"] = to_string(s.smoothed_covariance);
  if (s.nlos)
    j["nlos_injection"] = {{"fraction", s.nlos->fraction},
                           {"min_extra", s.nlos->min_extra},
                           {"max_extra", s.nlos->max_extra},
                           {"seed", s.nlos->seed},
                           {"injected", s.injected_nlos}};
  j["nees"] =
      s.nees_count
          ? nlohmann::json{{"count", s.nees_count}, {"mean", s.nees_mean}, {"inside_95", s.nees_inside_95}}
          : nlohmann::json(nullptr);
  return j;
}

std::string format_summary(const LocateSummary& s) {
  std::ostringstream os;
  os << "locate: " << s.located << " of " << s.fixes << " (epoch, tag) fixes located from " << s.epochs
     << " epochs, " << s.rows_read << " rows of " << s.ranges_file << " (" << s.dimension << "-D";
  if (s.tag_height) os << ", tag height " << *s.tag_height;
  os << (s.refine ? ", refined" : "") << (s.bias ? ", bias subtracted" : "")
     << (s.mode == "track"    ? ", tracked"
         : s.mode == "smooth" ? ", tracked and smoothed"
                              : "")
     << (s.mode == "single" && s.robust ? ", robust" : "") << ")\n";
  if (s.pattern_tags)
    os << "  bearing pattern of " << s.pattern_tags << " tag(s): "
       << (s.pattern_applied ? "applied with the track's heading"
                             : "not applied (single-epoch fixes have no heading; use --track)")
       << "\n";
  if (s.rejected_ranges) os << "  ranges rejected: " << s.rejected_ranges << "\n";
  if (s.nlos)
    os << "  NLOS injected: " << s.injected_nlos << " ranges (fraction " << s.nlos->fraction << ", seed "
       << s.nlos->seed << ")\n";
  if (s.track_restarts) os << "  track restarts: " << s.track_restarts << "\n";
  if (s.skipped())
    os << "  skipped fixes: " << s.skipped() << " (" << counts_text(s.skipped_by_reason) << ")\n";
  if (s.bad_rows)
    os << "  bad rows skipped: " << s.bad_rows << " (" << counts_text(s.bad_rows_by_reason) << ")\n";
  if (s.epochs_outside_window)
    os << "  outside the window: " << s.epochs_outside_window << " epochs, " << s.rows_outside_window
       << " rows\n";
  if (s.short_ranges)
    os << "  ranges shorter than the anchor-tag height difference: " << s.short_ranges << "\n";
  if (s.clamped_ranges) os << "  ranges below their bias (set to 0): " << s.clamped_ranges << "\n";
  if (!s.refine_status.empty()) os << "  refinement: " << counts_text(s.refine_status) << "\n";
  if (s.has_error) {
    os << "  error (" << s.dimension << "-D, m): " << statistics_text(s.error) << "\n";
    if (s.refine)
      os << "  error linear (" << s.dimension << "-D, m): " << statistics_text(s.error_linear) << "\n";
    if (s.nees_count)
      os << "  NEES: mean " << s.nees_mean << ", inside the 95% chi-square bound " << s.nees_inside_95
         << "\n";
  } else if (!s.error_note.empty()) {
    os << "  " << s.error_note << "\n";
  }
  return os.str();
}

CalibrateResult calibrate_stream(const AnchorTable& anchors, IdIndex& tags, const CalibrateSettings& settings,
                                 CsvScanner& ranges, BadRowPolicy& policy) {
  RangesReader reader(ranges, anchors, tags, policy);
  const RangeColumns columns = reader.columns();
  const SourceLocation header{ranges.file_name(), ranges.line(), 0};
  if (!columns.truth)
    throw InputError(header, "header",
                     "ground-truth columns gt_x,gt_y[,gt_z] (calibrate compares ranges with true distances)",
                     "none");
  if (settings.tag_height && anchors.dimension() != 3)
    throw std::invalid_argument("--height: expected anchors with a z column (" + anchors.file + " has none)");
  // How the true distance is formed (see CalibrateSettings).
  enum class Truth { horizontal, with_gt_z, with_height } model;
  CalibrateResult result;
  if (anchors.dimension() == 2 || (settings.dimension == 2 && !settings.tag_height)) {
    model = Truth::horizontal;
    result.truth_model = "horizontal";
  } else if (columns.truth_z) {
    model = Truth::with_gt_z;
    result.truth_model = "3-D with gt_z";
  } else if (settings.tag_height) {
    model = Truth::with_height;
    result.truth_model = "3-D with tag height " + format_number(*settings.tag_height);
  } else {
    throw InputError(header, "header",
                     "a gt_z column or --height Z (the true distance to 3-D anchors needs the tag height)",
                     "gt_x,gt_y only");
  }
  BiasCalibrator calibrator(anchors.count());
  // With the pattern: every fix with truth kept per tag for the heading (central differences).
  struct Kept {
    double t;
    Eigen::Vector2d truth;
    std::size_t first, count;  // into residuals
  };
  std::vector<std::vector<Kept>> kept;
  std::vector<std::pair<int, double>> residuals;  // (anchor, range - true distance)
  const auto on_epoch = [&](const CompletedEpoch& epoch) {
    for (const TagFix* fix : epoch.fixes) {
      if (!fix->has_truth) {
        result.rows_without_truth += fix->ranges.size();
        continue;
      }
      if (settings.pattern) {
        if (static_cast<std::size_t>(fix->tag) >= kept.size())
          kept.resize(static_cast<std::size_t>(fix->tag) + 1);
        kept[static_cast<std::size_t>(fix->tag)].push_back(
            {fix->t, fix->truth.head<2>(), residuals.size(), fix->ranges.size()});
      }
      for (const RangeMeasurement& m : fix->ranges) {
        const auto a = anchors.positions.col(m.anchor);
        double squared = (fix->truth.head<2>() - a.head<2>()).squaredNorm();
        if (model == Truth::with_gt_z) squared += std::pow(fix->truth.z() - a[2], 2);
        if (model == Truth::with_height) squared += std::pow(*settings.tag_height - a[2], 2);
        calibrator.add(m.anchor, fix->tag, m.range - std::sqrt(squared));
        if (settings.pattern) residuals.emplace_back(m.anchor, m.range - std::sqrt(squared));
        ++result.rows_used;
      }
    }
  };
  EpochAssembler assembler(anchors, tags, columns.epoch, ranges.file_name(), policy, settings.window,
                           on_epoch);
  RangeRow row;
  while (reader.next(row)) assembler.add(row);
  assembler.finish();
  result.pairs = calibrator.estimate();
  if (settings.pattern) {
    // Fitted after the constants (the medians stay what they are without the pattern), on
    // the residuals they leave: linear least squares in the pattern's terms per tag.
    const RangeBias constants = calibrator.table();
    BearingPatternFitter fitter(settings.pattern_first_harmonic);
    for (std::size_t tag = 0; tag < kept.size(); ++tag) {
      const std::vector<Kept>& path = kept[tag];
      for (std::size_t k = 1; k + 1 < path.size(); ++k) {
        const double dt = path[k + 1].t - path[k - 1].t;
        if (!(dt > 0) || dt > settings.pattern_max_gap) continue;
        const Eigen::Vector2d velocity = (path[k + 1].truth - path[k - 1].truth) / dt;
        const double speed = velocity.norm();
        if (!(speed > settings.pattern_min_speed)) continue;
        const Eigen::Vector2d heading = velocity / speed;
        for (std::size_t r = path[k].first; r < path[k].first + path[k].count; ++r) {
          const auto [anchor, residual] = residuals[r];
          const Eigen::Vector2d to_anchor = anchors.positions.col(anchor).head<2>() - path[k].truth;
          const double horizontal = to_anchor.norm();
          if (!(horizontal > 1e-9)) continue;
          double cos_b = 0, sin_b = 0;
          BearingPattern::bearing(to_anchor.x() / horizontal, to_anchor.y() / horizontal, heading.x(),
                                  heading.y(), cos_b, sin_b);
          fitter.add(static_cast<int>(tag), residual - constants.get(anchor, static_cast<int>(tag)), cos_b,
                     sin_b);
        }
      }
    }
    result.patterns = fitter.estimate(&result.pattern_skipped);
    for (std::size_t tag = 0; tag < kept.size(); ++tag) {
      const bool fitted = std::any_of(result.patterns.begin(), result.patterns.end(),
                                      [&](const auto& p) { return p.tag == static_cast<int>(tag); });
      const bool listed = std::find(result.pattern_skipped.begin(), result.pattern_skipped.end(),
                                    static_cast<int>(tag)) != result.pattern_skipped.end();
      if (!fitted && !listed && !kept[tag].empty()) result.pattern_skipped.push_back(static_cast<int>(tag));
    }
    std::sort(result.pattern_skipped.begin(), result.pattern_skipped.end());
  }
  result.rows_read = reader.rows_read();
  result.bad_rows = policy.skipped();
  result.epochs = assembler.epochs_seen();
  result.epochs_outside_window = assembler.epochs_outside_window();
  return result;
}

std::string calibration_table(const CalibrateResult& result, const CalibrateSettings& settings,
                              const AnchorTable& anchors, const IdIndex& tags, const std::string& source) {
  if (result.pairs.empty())
    throw std::invalid_argument(source +
                                ": expected ranges with ground truth in the chosen epochs, got none (" +
                                std::to_string(result.epochs) + " epochs in the window, " +
                                std::to_string(result.epochs_outside_window) + " outside)");
  if (settings.pattern && result.patterns.empty())
    throw std::invalid_argument(
        source + ": bearing pattern: expected fixes moving faster than " +
        format_number(settings.pattern_min_speed) +
        " m/s with anchors spread in bearing, got too few to fit a pattern for any tag");
  std::string text = format_bias_csv(result.pairs, anchors, tags);
  if (settings.pattern) text += format_bias_pattern_csv(result.patterns, anchors, tags);
  return text;
}

}  // namespace dcoupling::io
