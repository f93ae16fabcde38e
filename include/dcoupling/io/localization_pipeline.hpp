#pragma once
/// The CSV adapters of the localization pipeline (dcoupling::Locator) behind
/// `dcoupling locate` and `dcoupling calibrate`: ranges CSV in, positions CSV (or per-pair
/// biases) out, and a summary of what happened to every row and epoch.
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <string_view>

#include "dcoupling/io/localization_csv.hpp"
#include "dcoupling/localization/calibration.hpp"
#include "dcoupling/localization/locate_pipeline.hpp"

namespace dcoupling::io {

using Warn = std::function<void(const std::string&)>;

/// The pipeline's settings (dcoupling::LocateSettings) and what the stream adds: the window
/// of epochs, the bias file's name for messages, how many warnings are shown.
struct LocateStreamSettings : dcoupling::LocateSettings {
  std::string bias_file;  ///< for messages
  std::string rigid_body_file;  ///< for messages
  EpochWindow window;
  std::size_t max_warnings = 10;  ///< skipped-epoch and missing-bias warnings shown
};

/// The settings of `request` for `anchors` (window, bias and weights are the caller's):
/// dcoupling::resolve (InvalidInput naming the option as `spell` writes it), then the
/// anchors' geometry for the solve asked for: std::invalid_argument starting with the file,
/// for 3-D anchors that coincide once z is dropped (both ids and points) or degenerate
/// anchors (with the planar alternative when a free 3-D solve is ill-posed).
LocateStreamSettings locate_settings(const LocateRequest& request, const AnchorTable& anchors,
                                     const OptionSpelling& spell = {});

/// The pipeline's statistics and what the stream adds (rows, bytes, window, names).
struct LocateSummary : LocateStatistics {
  std::string ranges_file;
  std::uint64_t bytes = 0;
  std::uint64_t rows_read = 0;  ///< data lines
  std::uint64_t bad_rows = 0;   ///< skipped with --skip-bad
  std::map<std::string, std::uint64_t> bad_rows_by_reason;
  std::uint64_t rows_outside_window = 0;
  std::uint64_t epochs = 0;  ///< distinct epochs inside the window
  std::uint64_t epochs_outside_window = 0;
  std::vector<std::string> pairs_without_bias;  ///< "anchor A, tag T"
  std::string error_note;                       ///< why there is no error when truth came in
};

/// The header of the positions CSV for a run of `statistics`' mode and dimension.
std::string positions_header(const LocateStatistics& statistics);
/// Single-epoch robust fixes add `robust,rejected_anchors` after `rejected`: the verdict
/// (RobustVerdict: consistent, rejected, unexplained, not_tested) and the ids of the anchors
/// whose ranges were rejected, ';'-separated (TDoA: the rejected difference's pair as `A/B`).
bool has_verdict_columns(const LocateStatistics& statistics);
/// The rejected_anchors field of `record` (ids from `anchors`).
std::string rejected_anchors_field(const FixRecord& record, const IdIndex& anchors);
/// One record as a positions CSV row (appended to `out`), the columns of positions_header.
/// `anchors` names the rejected anchors (has_verdict_columns).
void append_positions_row(std::string& out, const FixRecord& record, const IdIndex& tags,
                          const LocateStatistics& statistics, const IdIndex* anchors = nullptr);

/// The messages locate warns with: a skipped fix, a pair without a bias.
std::string skipped_message(const RowNaming& rows, const TagFix& fix, std::int64_t epoch, const IdIndex& tags,
                            const std::string& why);
std::string missing_bias_pair(const AnchorTable& anchors, const IdIndex& tags, int anchor, int tag);

/// Reads `ranges`, writes `t,epoch,tag_id,x,y[,z]` (with --refine `x_linear,...`; tracking
/// `vx,vy[,vz]`; always the covariance `cov_xx,cov_xy,cov_yy` (3-D: xx,xy,xz,yy,yz,zz) and
/// `rejected`; with truth `err` and `err_linear`) to `out`: each epoch's rows as soon as the epoch is
/// complete, flushed before every read of the input that may block. Throws what the readers throw
/// (InputError) and std::invalid_argument from the localizer set-up. The rows are the
/// pipeline's FixRecords (append_positions_row).
LocateSummary locate_stream(const AnchorTable& anchors, IdIndex& tags, const LocateStreamSettings& settings,
                            CsvScanner& ranges, ByteSink& out, BadRowPolicy& policy, const Warn& warn);

/// The pipeline over any source of ranges rows (a file's RangesReader, columns in memory:
/// RangeTableSource) without a format on either side: every record to `on_record` (with the
/// run's statistics so far: dimension, mode, columns), `on_start` once before the first. The
/// source's tdoa must be settings.tdoa; its RowNaming names rows in warnings and errors. What
/// locate_stream runs, and Python's locate() with numpy columns.
using OnRecord = std::function<void(const FixRecord&, const LocateStatistics&)>;
LocateSummary locate_records(const AnchorTable& anchors, IdIndex& tags, const LocateStreamSettings& settings,
                             RangeSource& ranges, BadRowPolicy& policy, const Warn& warn,
                             const OnRecord& on_record,
                             const std::function<void(const LocateStatistics&)>& on_start = {});

/// A few lines for stderr.
std::string format_summary(const LocateSummary& summary);

/// `locate --simulate`: measurements simulated from the ground truth of a ranges file (its
/// epochs, tags, times and which anchors reported in each), written as a ranges CSV
/// `t,epoch,anchor_id,tag_id,range,gt_x,gt_y[,gt_z]` or a TDoA CSV
/// `t,epoch,anchor_a,anchor_b,tag_id,tdoa,gt_x,gt_y[,gt_z]` (dcoupling::MeasurementSimulator).
struct SimulateSettings {
  bool tdoa = false;
  MeasurementSimulation simulation;
  /// The tag's z for the true distance to 3-D anchors when the file has no gt_z.
  std::optional<double> tag_height;
  EpochWindow window;
};

struct SimulateSummary {
  std::uint64_t rows_read = 0, fixes = 0, fixes_without_truth = 0, measurements = 0, outliers = 0;
};

/// Throws InputError when the file has no ground truth, or 3-D anchors meet truth without
/// gt_z and no tag height.
SimulateSummary simulate_stream(const AnchorTable& anchors, IdIndex& tags, const SimulateSettings& settings,
                                CsvScanner& ranges, ByteSink& out, BadRowPolicy& policy);

struct CalibrateSettings {
  /// How the true distance is formed: 3-D |gt - a| with gt_z; else with the tag at
  /// `calibration.tag_height`; dimension 2 without a height: horizontal (anchors' z ignored).
  int dimension = 0;
  EpochWindow window;
  /// The core's options: the tag height and the bearing pattern (calibration.truth is set by
  /// calibrate_records from the dimension, the height and the columns the ranges have).
  CalibrationOptions calibration;
};

/// request.validate(), then the settings (the window left for the caller).
CalibrateSettings calibrate_settings(const CalibrateRequest& request, int anchor_dimension,
                                     const OptionSpelling& spell = {});

struct CalibrateResult {
  std::vector<BiasCalibrator::PairBias> pairs;
  std::vector<BearingPatternFitter::TagPattern> patterns;  ///< with settings.pattern
  std::vector<int> pattern_skipped;  ///< tags without enough moving samples spread in bearing
  std::uint64_t rows_read = 0, rows_used = 0, rows_without_truth = 0, bad_rows = 0;
  std::uint64_t epochs = 0, epochs_outside_window = 0;
  std::string truth_model;  ///< "3-D with gt_z", "3-D with tag height Z", "horizontal"
};

/// Median of (range - true distance) per (anchor, tag) over the epochs in the window.
/// Throws InputError when the file has no ground truth or the true distance cannot be formed.
CalibrateResult calibrate_stream(const AnchorTable& anchors, IdIndex& tags, const CalibrateSettings& settings,
                                 CsvScanner& ranges, BadRowPolicy& policy);
/// The same over any source of range rows; `header` locates the errors about missing truth.
CalibrateResult calibrate_records(const AnchorTable& anchors, IdIndex& tags,
                                  const CalibrateSettings& settings, RangeSource& ranges,
                                  const SourceLocation& header, BadRowPolicy& policy);

/// The bias file of a calibration (`dcoupling calibrate`'s standard output, what --bias and
/// locate(bias=...) read): the per-pair rows, then with settings.pattern each tag's pattern rows.
/// Throws std::invalid_argument naming `source` when there were no ranges with ground truth in
/// the window, or a pattern was asked for and none could be fitted.
std::string calibration_table(const CalibrateResult& result, const CalibrateSettings& settings,
                              const AnchorTable& anchors, const IdIndex& tags, const std::string& source);

}  // namespace dcoupling::io
