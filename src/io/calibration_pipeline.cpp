// `dcoupling calibrate` and Python's calibrate: per-(anchor, tag) range bias from ranges with
// ground truth (BiasCalibrator), and the bearing pattern fitted on what the constants leave.
#include <algorithm>
#include <cmath>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/io/anchor_tables.hpp"
#include "dcoupling/io/localization_pipeline.hpp"
#include "dcoupling/io/number_format.hpp"

namespace dcoupling::io {

CalibrateSettings calibrate_settings(const CalibrateRequest& request, int anchor_dimension,
                                     const OptionSpelling& spell) {
  request.validate(anchor_dimension, spell);
  CalibrateSettings settings;
  settings.dimension = request.dimension;
  settings.tag_height = request.height;
  settings.pattern = request.pattern;
  settings.pattern_first_harmonic = request.pattern_harmonics.front() == 1;
  settings.pattern_min_speed = request.pattern_min_speed;
  return settings;
}

CalibrateResult calibrate_stream(const AnchorTable& anchors, IdIndex& tags, const CalibrateSettings& settings,
                                 CsvScanner& ranges, BadRowPolicy& policy) {
  RangesReader reader(ranges, anchors, tags, policy);
  return calibrate_records(anchors, tags, settings, reader,
                           SourceLocation{ranges.file_name(), ranges.line(), 0}, policy);
}

namespace {

// How calibrate forms the true distance (see CalibrateSettings): horizontal (2-D anchors or a
// planar calibration), 3-D with the gt_z column, or 3-D with the tag height.
enum class TruthModel { horizontal, with_gt_z, with_height };

TruthModel calibration_truth(const AnchorTable& anchors, const CalibrateSettings& settings,
                             const RangeColumns& columns, const SourceLocation& header,
                             CalibrateResult& result) {
  if (!columns.truth)
    throw InputError(header, "header",
                     "ground-truth columns gt_x,gt_y[,gt_z] (calibrate compares ranges with true distances)",
                     "none");
  if (settings.tag_height && anchors.dimension() != 3)
    throw InvalidInput("tag_height", "anchors with a z column (" + anchors.file + " has none)");
  if (anchors.dimension() == 2 || (settings.dimension == 2 && !settings.tag_height)) {
    result.truth_model = "horizontal";
    return TruthModel::horizontal;
  }
  if (columns.truth_z) {
    result.truth_model = "3-D with gt_z";
    return TruthModel::with_gt_z;
  }
  if (settings.tag_height) {
    result.truth_model = "3-D with tag height " + format_number(*settings.tag_height);
    return TruthModel::with_height;
  }
  throw InputError(header, "header",
                   "a gt_z column or --height Z (the true distance to 3-D anchors needs the tag height)",
                   "gt_x,gt_y only");
}

// A fix with truth kept for the bearing pattern: its time, true position and its residuals.
struct KeptFix {
  double t;
  Eigen::Vector2d truth;
  std::size_t first, count;  // into the residuals
};

// The bearing pattern, fitted after the constants (the medians stay what they are without the
// pattern) on the residuals they leave: linear least squares in the pattern's terms per tag,
// the heading from central differences of the true path. Tags with too few moving fixes are
// listed in result.pattern_skipped.
void fit_bearing_patterns(const std::vector<std::vector<KeptFix>>& kept,
                          const std::vector<std::pair<int, double>>& residuals, const RangeBias& constants,
                          const AnchorTable& anchors, const CalibrateSettings& settings,
                          CalibrateResult& result) {
  BearingPatternFitter fitter(settings.pattern_first_harmonic);
  for (std::size_t tag = 0; tag < kept.size(); ++tag) {
    const std::vector<KeptFix>& path = kept[tag];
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

}  // namespace

CalibrateResult calibrate_records(const AnchorTable& anchors, IdIndex& tags,
                                  const CalibrateSettings& settings, RangeSource& reader,
                                  const SourceLocation& header, BadRowPolicy& policy) {
  const RangeColumns columns = reader.columns();
  CalibrateResult result;
  const TruthModel model = calibration_truth(anchors, settings, columns, header, result);
  BiasCalibrator calibrator(anchors.count());
  // With the pattern: every fix with truth kept per tag for the heading.
  std::vector<std::vector<KeptFix>> kept;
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
        if (model == TruthModel::with_gt_z) squared += std::pow(fix->truth.z() - a[2], 2);
        if (model == TruthModel::with_height) squared += std::pow(*settings.tag_height - a[2], 2);
        calibrator.add(m.anchor, fix->tag, m.range - std::sqrt(squared));
        if (settings.pattern) residuals.emplace_back(m.anchor, m.range - std::sqrt(squared));
        ++result.rows_used;
      }
    }
  };
  EpochAssembler assembler(anchors, tags, columns.epoch, reader.naming(), policy, settings.window, on_epoch);
  RangeRow row;
  while (reader.next(row)) assembler.add(row);
  assembler.finish();
  result.pairs = calibrator.estimate();
  if (settings.pattern) fit_bearing_patterns(kept, residuals, calibrator.table(), anchors, settings, result);
  result.rows_read = reader.rows_read();
  result.bad_rows = policy.skipped();
  result.epochs = assembler.epochs_seen();
  result.epochs_outside_window = assembler.epochs_outside_window();
  return result;
}

std::string calibration_table(const CalibrateResult& result, const CalibrateSettings& settings,
                              const AnchorTable& anchors, const IdIndex& tags, const std::string& source) {
  if (result.pairs.empty())
    throw InvalidInput(source, "ranges with ground truth in the chosen epochs",
                       "none (" + std::to_string(result.epochs) + " epochs in the window, " +
                           std::to_string(result.epochs_outside_window) + " outside)");
  if (settings.pattern && result.patterns.empty())
    throw InvalidInput(source + ": bearing pattern",
                       "fixes moving faster than " + format_number(settings.pattern_min_speed) +
                           " m/s with anchors spread in bearing",
                       "too few to fit a pattern for any tag");
  std::string text = format_bias_csv(result.pairs, anchors, tags);
  if (settings.pattern) text += format_bias_pattern_csv(result.patterns, anchors, tags);
  return text;
}

}  // namespace dcoupling::io
