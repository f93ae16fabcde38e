// `dcoupling calibrate` and Python's calibrate over any source of range rows: the truth model from
// the columns (errors at the header), epochs assembled into the core's Calibrator
// (localization/calibration.hpp), and the bias table it writes.
#include <utility>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"
#include "dcoupling/io/anchor_tables.hpp"
#include "dcoupling/io/localization_pipeline.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/localization/calibration.hpp"

namespace dcoupling::io {

CalibrateSettings calibrate_settings(const CalibrateRequest& request, int anchor_dimension,
                                     const OptionSpelling& spell) {
  request.validate(anchor_dimension, spell);
  CalibrateSettings settings;
  settings.dimension = request.dimension;
  settings.calibration.tag_height = request.height;
  settings.calibration.pattern = request.pattern;
  settings.calibration.pattern_first_harmonic = request.pattern_harmonics.front() == 1;
  settings.calibration.pattern_min_speed = request.pattern_min_speed;
  return settings;
}

CalibrateResult calibrate_stream(const AnchorTable& anchors, IdIndex& tags, const CalibrateSettings& settings,
                                 CsvScanner& ranges, BadRowPolicy& policy) {
  RangesReader reader(ranges, anchors, tags, policy);
  return calibrate_records(anchors, tags, settings, reader,
                           SourceLocation{ranges.file_name(), ranges.line(), 0}, policy);
}

namespace {

// How calibrate forms the true distance (see CalibrateSettings), from the columns the ranges
// have: horizontal (2-D anchors or a planar calibration), 3-D with the gt_z column, or 3-D with
// the tag height; errors located at the header.
CalibrationTruth calibration_truth(const AnchorTable& anchors, const CalibrateSettings& settings,
                                   const RangeColumns& columns, const SourceLocation& header,
                                   CalibrateResult& result) {
  if (!columns.truth)
    throw InputError(header, "header",
                     "ground-truth columns gt_x,gt_y[,gt_z] (calibrate compares ranges with true distances)",
                     "none");
  if (settings.calibration.tag_height && anchors.dimension() != 3)
    throw InvalidInput("tag_height", "anchors with a z column (" + anchors.file + " has none)");
  if (anchors.dimension() == 2 || (settings.dimension == 2 && !settings.calibration.tag_height)) {
    result.truth_model = "horizontal";
    return CalibrationTruth::horizontal;
  }
  if (columns.truth_z) {
    result.truth_model = "3-D with gt_z";
    return CalibrationTruth::with_gt_z;
  }
  if (settings.calibration.tag_height) {
    result.truth_model = "3-D with tag height " + format_number(*settings.calibration.tag_height);
    return CalibrationTruth::with_height;
  }
  throw InputError(header, "header",
                   "a gt_z column or --height Z (the true distance to 3-D anchors needs the tag height)",
                   "gt_x,gt_y only");
}

}  // namespace

CalibrateResult calibrate_records(const AnchorTable& anchors, IdIndex& tags,
                                  const CalibrateSettings& settings, RangeSource& reader,
                                  const SourceLocation& header, BadRowPolicy& policy) {
  const RangeColumns columns = reader.columns();
  CalibrateResult result;
  CalibrationOptions options = settings.calibration;
  options.truth = calibration_truth(anchors, settings, columns, header, result);
  Calibrator calibrator(anchors.positions, options);
  EpochAssembler assembler(anchors, tags, columns.epoch, reader.naming(), policy, settings.window,
                           [&](const CompletedEpoch& epoch) { calibrator.add(epoch); });
  RangeRow row;
  while (reader.next(row)) assembler.add(row);
  assembler.finish();
  Calibration calibration = calibrator.finish();
  result.pairs = std::move(calibration.pairs);
  result.patterns = std::move(calibration.patterns);
  result.pattern_skipped = std::move(calibration.pattern_skipped);
  result.rows_used = calibration.rows_used;
  result.rows_without_truth = calibration.rows_without_truth;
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
                       "none (" + value_text(result.epochs) + " epochs in the window, " +
                           value_text(result.epochs_outside_window) + " outside)");
  if (settings.calibration.pattern && result.patterns.empty())
    throw InvalidInput(source + ": bearing pattern",
                       "fixes moving faster than " + format_number(settings.calibration.pattern_min_speed) +
                           " m/s with anchors spread in bearing",
                       "too few to fit a pattern for any tag");
  std::string text = format_bias_csv(result.pairs, anchors, tags);
  if (settings.calibration.pattern) text += format_bias_pattern_csv(result.patterns, anchors, tags);
  return text;
}

}  // namespace dcoupling::io
