#include "dcoupling/io/localization_pipeline.hpp"
#include "dcoupling/core/shape_text.hpp"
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

nlohmann::json statistics_json(const ErrorStatistics& s) {
  return {{"count", s.count}, {"mean", s.mean}, {"median", s.median},
          {"rmse", s.rmse},   {"p95", s.p95},   {"max", s.max}};
}

std::string counts_text(const std::map<std::string, std::uint64_t>& counts) {
  std::string s;
  for (const auto& [reason, n] : counts) s += (s.empty() ? "" : ", ") + reason + " " + value_text(n);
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

std::string positions_header(const LocateStatistics& statistics) {
  static const char* const names[3] = {"x", "y", "z"};
  const int n = statistics.dimension;
  const bool velocity = statistics.mode != "single";
  std::string h = "t,epoch,tag_id";
  for (int k = 0; k < n; ++k) h += std::string(",") + names[k];
  if (statistics.refine)
    for (int k = 0; k < n; ++k) h += std::string(",") + names[k] + "_linear";
  if (velocity)
    for (int k = 0; k < n; ++k) h += std::string(",v") + names[k];
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j) h += std::string(",cov_") + names[i] + names[j];
  h += ",rejected";
  if (has_verdict_columns(statistics)) h += ",robust,rejected_anchors";
  if (statistics.has_error) h += statistics.refine ? ",err,err_linear" : ",err";
  return h + "\n";
}

bool has_verdict_columns(const LocateStatistics& statistics) {
  return statistics.mode == "single" && statistics.robust;
}

std::string rejected_anchors_field(const FixRecord& r, const IdIndex& anchors) {
  if (r.rejected_tdoa_a >= 0) return anchors.id(r.rejected_tdoa_a) + "/" + anchors.id(r.rejected_tdoa_b);
  std::string field;
  const std::uint64_t rejected = r.measured_mask & ~r.used_mask;
  for (int a = 0; a < 64; ++a)
    if (rejected >> a & 1U) field += (field.empty() ? "" : ";") + anchors.id(a);
  return field;
}

void append_positions_row(std::string& out, const FixRecord& r, const IdIndex& tags,
                          const LocateStatistics& statistics, const IdIndex* anchors) {
  const int n = statistics.dimension;
  append_number(out, r.t);
  out += ',';
  append_integer(out, r.epoch);
  out += ',';
  out += tags.id(r.tag);
  append_coordinates(out, r.x);
  append_coordinates(out, r.x_linear);
  append_coordinates(out, r.velocity);
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j) {
      out += ',';
      append_number(out, r.cov(i, j));
    }
  out += ',';
  append_integer(out, r.rejected);
  if (has_verdict_columns(statistics)) {
    out += ',';
    out += to_string(r.robust);
    out += ',';
    if (anchors) out += rejected_anchors_field(r, *anchors);
  }
  if (statistics.has_error) {
    out += ',';
    if (r.has_truth) {
      append_number(out, r.err);
      if (statistics.refine) {
        out += ',';
        append_number(out, r.err_linear);
      }
    } else if (statistics.refine) {
      out += ',';
    }
  }
  out += '\n';
}

std::string skipped_message(const RowNaming& rows, const TagFix& fix, std::int64_t epoch, const IdIndex& tags,
                            const std::string& why) {
  return rows.at(fix.line) + ": epoch " + value_text(epoch) + ", tag '" + tags.id(fix.tag) +
         "' skipped: " + why;
}

std::string missing_bias_pair(const AnchorTable& anchors, const IdIndex& tags, int anchor, int tag) {
  return "anchor '" + anchors.ids.id(anchor) + "', tag '" + tags.id(tag) + "'";
}

namespace {

void check_anchor_geometry(const AnchorTable& anchors, const LocalizerOptions& options,
                           const OptionSpelling& spell) {
  const int solve_dimension = options.dimension == 0 ? anchors.dimension() : options.dimension;
  const auto name = [&](std::string_view option) { return spelled(spell, option); };
  const std::string height_flag = name("height"), dimension_flag = name("dimension");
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
    for (int i = 0; i < anchors.count(); ++i)
      for (int j = i + 1; j < anchors.count(); ++j)
        if ((plane.col(i) - plane.col(j)).norm() <= tolerance)
          throw InvalidInput(
              anchors.file + ": anchors '" + anchors.ids.id(i) + "' " + point(anchors.positions.col(i)) +
                  " and '" + anchors.ids.id(j) + "' " + point(anchors.positions.col(j)),
              "anchors distinct in the x-y plane " +
                  (options.tag_height ? "(" + height_flag + " solves x, y from horizontal ranges)"
                                      : "(" + dimension_flag + " 2 drops z)"),
              "the same projection " + point(plane.col(i)) + ", closer than the tolerance " +
                  six_digits(tolerance) + " (" + format_number(relative) +
                  " x the projected anchors' extent)");
  }
  try {
    const RangeLocalizer probe(anchors.positions, options);
  } catch (const InvalidInput& e) {
    std::string got = e.got();
    if (anchors.dimension() == 3 && solve_dimension == 3 &&
        is_degenerate(analyze_anchor_geometry(anchors.positions), options.min_flatness))
      got += ". A free 3-D solve is ill-posed here: give the tag height with " + height_flag +
             " Z to solve x, y in the plane from horizontal ranges sqrt(r^2 - (z_a - Z)^2), or " +
             dimension_flag + " 2 to take the ranges as horizontal";
    // The core names anchors by index; the file's reader knows them by id.
    std::string field = anchors.file + ": " + e.field();
    std::vector<std::size_t> entries = e.entries();
    if (e.field() == "anchors" && !entries.empty() && std::ranges::all_of(entries, [&](std::size_t k) {
          return k < static_cast<std::size_t>(anchors.count());
        })) {
      field = anchors.file + ": anchor" + (entries.size() > 1 ? "s" : "");
      for (std::size_t k = 0; k < entries.size(); ++k)
        field += (k ? " and '" : " '") + anchors.ids.id(static_cast<int>(entries[k])) + "'";
      entries.clear();
    }
    throw InvalidInput(field, std::move(entries), e.expected(), got);
  }
}

}  // namespace

LocateStreamSettings locate_settings(const LocateRequest& request, const AnchorTable& anchors,
                                     const OptionSpelling& spell) {
  LocateStreamSettings settings;
  static_cast<dcoupling::LocateSettings&>(settings) =
      resolve(request, anchors.count(), anchors.dimension(), spell);
  check_anchor_geometry(anchors, settings.localizer, spell);
  return settings;
}

LocateSummary locate_records(const AnchorTable& anchors, IdIndex& tags, const LocateStreamSettings& settings,
                             RangeSource& reader, BadRowPolicy& policy, const Warn& warn,
                             const OnRecord& on_record,
                             const std::function<void(const LocateStatistics&)>& on_start) {
  const RangeColumns columns = reader.columns();
  if (columns.tdoa != settings.tdoa)
    throw std::invalid_argument("locate_records: a source of " +
                                std::string(columns.tdoa ? "TDoA" : "range") + " rows for settings of " +
                                (settings.tdoa ? "TDoA" : "ranges"));
  const RowNaming& rows = reader.naming();
  const int truth_dimension = columns.truth_z ? 3 : columns.truth ? 2 : 0;
  LocateSummary summary;
  summary.ranges_file = rows.source();
  std::size_t skip_warnings = 0;
  LocateEvents events;
  const LocateStatistics* statistics = nullptr;
  events.record = [&](const FixRecord& record) { on_record(record, *statistics); };
  events.skipped = [&](const TagFix& fix, std::int64_t epoch, LocateStatus, const std::string& why) {
    if (warn && skip_warnings++ < settings.max_warnings) warn(skipped_message(rows, fix, epoch, tags, why));
  };
  events.missing_bias = [&](int anchor, int tag) {
    const std::string pair = missing_bias_pair(anchors, tags, anchor, tag);
    summary.pairs_without_bias.push_back(pair);
    if (warn) warn(settings.bias_file + ": no bias for " + pair + "; its ranges are used uncorrected");
  };
  events.time_backwards = [&](const TagFix& fix, std::int64_t epoch, double previous_t) {
    rows.fail(fix.line, 0, "t",
              "times that do not go backwards for a tracked tag (tag '" + tags.id(fix.tag) +
                  "' was at t = " + format_number(previous_t) + "; epoch " + value_text(epoch) + ")",
              format_number(fix.t));
  };
  Locator locator(anchors.positions, settings, truth_dimension, std::move(events));
  statistics = &locator.statistics();
  if (columns.truth && !statistics->has_error)
    summary.error_note = "the ground truth has no gt_z: no error for a 3-D solve";
  if (on_start) on_start(*statistics);
  EpochAssembler assembler(
      anchors, tags, columns.epoch, rows, policy, settings.window, [&](const CompletedEpoch& epoch) {
        if (settings.rigid_body)
          for (const TagFix* fix : epoch.fixes)
            if (!settings.rigid_body->offset(fix->tag))
              rows.fail(fix->line, 0, "tag_id", "a tag of the rigid body in " + settings.rigid_body_file,
                        "'" + tags.id(fix->tag) + "'");
        locator.add(epoch);
      });
  RangeRow row;
  while (reader.next(row)) assembler.add(row);
  assembler.finish();
  static_cast<LocateStatistics&>(summary) = locator.finish();
  summary.bytes = reader.bytes_read();
  summary.rows_read = reader.rows_read();
  summary.bad_rows = policy.skipped();
  for (const auto& [reason, count] : policy.by_reason()) summary.bad_rows_by_reason[reason] = count;
  summary.rows_outside_window = assembler.rows_outside_window();
  summary.epochs = assembler.epochs_seen();
  summary.epochs_outside_window = assembler.epochs_outside_window();
  return summary;
}

LocateSummary locate_stream(const AnchorTable& anchors, IdIndex& tags, const LocateStreamSettings& settings,
                            CsvScanner& ranges, ByteSink& out, BadRowPolicy& policy, const Warn& warn) {
  std::string buffer;
  const auto flush = [&] {
    if (!buffer.empty()) out.write(buffer);
    buffer.clear();
  };
  ranges.set_before_read(flush);  // a live pipe sees each epoch before the next read can block
  const auto on_record = [&](const FixRecord& record, const LocateStatistics& statistics) {
    append_positions_row(buffer, record, tags, statistics, &anchors.ids);
    if (buffer.size() >= (std::size_t{1} << 16)) flush();
  };
  LocateSummary summary;
  try {
    RangesReader reader(ranges, anchors, tags, policy, settings.tdoa);
    summary =
        locate_records(anchors, tags, settings, reader, policy, warn, on_record,
                       [&](const LocateStatistics& statistics) { buffer = positions_header(statistics); });
  } catch (...) {
    flush();  // what was complete before the error, as a live pipe would have seen it
    throw;
  }
  flush();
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
                            {"below", s.tracker.pattern_hold_heading ? "hold" : "off"}};
  // The option's spelling (pattern_below, smooth_covariance); the older keys stay beside them
  // for one release (docs/localization.md, "Summary keys").
  if (s.pattern_tags) j["bearing_pattern"]["below_min_speed"] = j["bearing_pattern"]["below"];
  if (s.refine) j["refine_status"] = s.refine_status;
  j["error"] = s.has_error ? statistics_json(s.error) : nlohmann::json(nullptr);
  if (s.refine) j["error_linear"] = s.has_error ? statistics_json(s.error_linear) : nlohmann::json(nullptr);
  if (!s.error_note.empty()) j["error_note"] = s.error_note;
  j["mode"] = s.mode;
  if (s.tdoa) j["measurements"] = "tdoa";
  j["robust"] = s.robust;
  j["rejected_ranges"] = s.rejected_ranges;
  if (!s.robust_verdicts.empty()) j["robust_test"] = s.robust_verdicts;
  if (s.mode != "single")
    j["tracker"] = {{"process_noise", s.tracker.process_noise},
                    {"range_sigma", s.tracker.range_sigma},
                    {"gate", s.tracker.gate},
                    {"restarts", s.track_restarts},
                    {"innovation_mean", s.innovation_mean}};
  if (s.rigid_body_tags)
    j["rigid_body"] = {{"tags", s.rigid_body_tags},
                       {"angular_process_noise", s.tracker.angular_process_noise}};
  if (s.mode == "smooth") j["smooth_covariance"] = j["smoothed_covariance"] = to_string(s.smooth_covariance);
  if (s.smooth_lag) j["smooth_lag"] = *s.smooth_lag;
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
         : s.mode == "smooth" ? (s.smooth_lag ? ", tracked and smoothed with a fixed lag of " +
                                                    format_number(*s.smooth_lag) + " s"
                                              : std::string(", tracked and smoothed"))
                              : "")
     << (s.mode == "single" && s.robust ? ", robust" : "") << (s.tdoa ? ", TDoA" : "")
     << (s.rigid_body_tags ? ", " + value_text(s.rigid_body_tags) + " tags as one rigid body" : "") << ")\n";
  if (s.pattern_tags)
    os << "  bearing pattern of " << s.pattern_tags << " tag(s): "
       << (s.pattern_applied ? "applied with the track's heading"
                             : "not applied (single-epoch fixes have no heading; use --track)")
       << "\n";
  if (s.rejected_ranges) os << "  ranges rejected: " << s.rejected_ranges << "\n";
  if (s.robust_verdicts.count("unexplained"))
    os << "  robust test: " << counts_text(s.robust_verdicts)
       << " (unexplained: inconsistent, but no one or two ranges explain it; all kept)\n";
  if (s.nlos)
    os << "  NLOS injected: " << s.injected_nlos << " ranges (fraction " << s.nlos->fraction << ", seed "
       << s.nlos->seed << ")\n";
  if (s.track_restarts) os << "  track restarts: " << s.track_restarts << "\n";
  if (s.track_resets) os << "  track restarts after time went backwards: " << s.track_resets << "\n";
  if (s.looks_uncalibrated())
    os << "  warning: the tracker's mean normalised innovation is " << s.innovation_mean
       << " (calibrated ranges give "
       << "about 0.2): the ranges look biased, and a track on them can be worse than single-epoch fixes; fit "
          "a bias "
          "table with `dcoupling calibrate` on a recording with ground truth and pass it with --bias\n";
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

SimulateSummary simulate_stream(const AnchorTable& anchors, IdIndex& tags, const SimulateSettings& settings,
                                CsvScanner& ranges, ByteSink& out, BadRowPolicy& policy) {
  RangesReader reader(ranges, anchors, tags, policy);
  const RangeColumns columns = reader.columns();
  const SourceLocation header{ranges.file_name(), ranges.line(), 0};
  if (!columns.truth)
    throw InputError(header, "header",
                     "ground-truth columns gt_x,gt_y[,gt_z] (the simulation measures from them)", "none");
  if (anchors.dimension() == 3 && !columns.truth_z && !settings.tag_height)
    throw InputError(header, "header",
                     "a gt_z column or --height Z (true distances to 3-D anchors need the tag height)",
                     "gt_x,gt_y only");
  MeasurementSimulator simulator(anchors.positions, settings.simulation);
  SimulateSummary summary;
  std::string buffer = settings.tdoa ? "t,epoch,anchor_a,anchor_b,tag_id,tdoa,gt_x,gt_y"
                                     : "t,epoch,anchor_id,tag_id,range,gt_x,gt_y";
  buffer += columns.truth_z ? ",gt_z\n" : "\n";
  std::vector<int> present;
  std::vector<RangeMeasurement> simulated_ranges;
  std::vector<TdoaMeasurement> simulated_tdoas;
  const auto on_epoch = [&](const CompletedEpoch& epoch) {
    for (const TagFix* fix : epoch.fixes) {
      ++summary.fixes;
      if (!fix->has_truth) {
        ++summary.fixes_without_truth;
        continue;
      }
      Eigen::Vector3d truth = fix->truth;
      if (!columns.truth_z) truth.z() = settings.tag_height.value_or(0.0);
      present.clear();
      for (const RangeMeasurement& m : fix->ranges) present.push_back(m.anchor);
      std::sort(present.begin(), present.end());
      const auto prefix = [&] {
        append_number(buffer, fix->t);
        buffer += ',';
        append_integer(buffer, epoch.epoch);
        buffer += ',';
      };
      const auto suffix = [&] {
        for (int k = 0; k < (columns.truth_z ? 3 : 2); ++k) {
          buffer += ',';
          append_number(buffer, fix->truth[k]);
        }
        buffer += '\n';
      };
      if (settings.tdoa) {
        simulator.tdoas(truth, present, simulated_tdoas);
        for (const TdoaMeasurement& m : simulated_tdoas) {
          prefix();
          buffer +=
              anchors.ids.id(m.anchor_a) + ',' + anchors.ids.id(m.anchor_b) + ',' + tags.id(fix->tag) + ',';
          append_number(buffer, m.tdoa);
          suffix();
        }
        summary.measurements += simulated_tdoas.size();
      } else {
        simulator.ranges(truth, present, simulated_ranges);
        for (const RangeMeasurement& m : simulated_ranges) {
          prefix();
          buffer += anchors.ids.id(m.anchor) + ',' + tags.id(fix->tag) + ',';
          append_number(buffer, m.range);
          suffix();
        }
        summary.measurements += simulated_ranges.size();
      }
    }
  };
  EpochAssembler assembler(anchors, tags, columns.epoch, reader.naming(), policy, settings.window, on_epoch);
  RangeRow row;
  while (reader.next(row)) assembler.add(row);
  assembler.finish();
  // Written once the whole input has been read: bad input leaves no half-written output.
  out.write(buffer);
  summary.rows_read = reader.rows_read();
  summary.outliers = simulator.outliers();
  return summary;
}

}  // namespace dcoupling::io
