#pragma once
/// The streams behind `dcoupling locate` and `dcoupling calibrate`: ranges CSV in,
/// positions CSV (or per-pair biases) out, and a summary of what happened to every row
/// and epoch.
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "dcoupling/io/localization_csv.hpp"
#include "dcoupling/localization/error_statistics.hpp"
#include "dcoupling/localization/range_tracker.hpp"

namespace dcoupling::io {

using Warn = std::function<void(const std::string&)>;

/// The covariance a smoothed fix reports. `rts` is the smoother's own, exact for white range
/// errors; `filtered` keeps the forward filter's: on real UWB ranges the error left after
/// the bias table is correlated over seconds (autocorrelation about 0.5 at 5 s on the
/// committed recording), so the backward pass removes little of it while the RTS
/// covariance shrinks about 2.7-fold and would claim an accuracy the fixes do not have
/// (docs/localization.md). The filtered covariance bounds the smoothed one in the model.
enum class SmoothedCovariance { filtered, rts };
const char* to_string(SmoothedCovariance c);

struct LocateSettings {
  LocalizerOptions localizer;
  const RangeBias* bias = nullptr;  ///< subtracted per (anchor, tag) when set
  std::string bias_file;            ///< for messages
  EpochWindow window;
  std::size_t max_warnings = 10;  ///< skipped-epoch and missing-bias warnings shown
  /// Track each tag with the EKF (RangeTracker) instead of single-epoch fixes; its
  /// dimension, height and flatness come from `localizer`.
  bool track = false;
  /// With track: RTS-smooth each tag's track; the rows are then written at the end of input.
  bool smooth = false;
  SmoothedCovariance smoothed_covariance = SmoothedCovariance::filtered;
  TrackerOptions tracker;
  /// Seeded extra NLOS length added to ranges after bias subtraction (measurements, tests).
  std::optional<NlosInjection> nlos;
};

/// What a user asks `locate` for, as `dcoupling locate`'s flags and the Python keywords
/// give it; locate_settings turns it into LocateSettings once, for both.
struct LocateRequest {
  std::optional<double> height;  ///< known tag height: a planar solve
  int dimension = 0;             ///< 0: the anchors' (2 with a height)
  bool refine = false;
  double min_flatness = LocalizerOptions{}.min_flatness;
  bool robust = true;
  double robust_threshold = LocalizerOptions{}.robust_threshold;
  std::optional<double> range_sigma;
  bool track = false, smooth = false;
  SmoothedCovariance smoothed_covariance = SmoothedCovariance::filtered;
  double process_noise = TrackerOptions{}.process_noise;
  double gate = TrackerOptions{}.gate;
  double pattern_min_speed = TrackerOptions{}.pattern_min_speed;
  bool pattern_hold_heading = TrackerOptions{}.pattern_hold_heading;
  bool pattern_jacobian = TrackerOptions{}.pattern_jacobian;
  std::optional<NlosInjection> nlos;
};

/// How the caller spells the options in messages: the CLI's flags or Python's keywords.
struct LocateOptionNames {
  const char* height;       ///< "--height Z" or "height=Z"
  const char* dimension;    ///< "--dimension 2" or "dimension=2"
  const char* inject_nlos;  ///< "--inject-nlos" or "inject_nlos"
  static LocateOptionNames cli() { return {"--height Z", "--dimension 2", "--inject-nlos"}; }
  static LocateOptionNames python() { return {"height=Z", "dimension=2", "inject_nlos"}; }
};

/// The settings of `request` for `anchors` (window, bias and weights are the caller's).
/// Throws std::invalid_argument naming the option: bad NLOS injection, tracker options that
/// do not fit the anchors, or anchors that cannot be solved as asked (3-D anchors that
/// coincide once z is dropped, with both ids and points; degenerate anchors, with the
/// planar alternative when a free 3-D solve is ill-posed). Messages start with the file.
LocateSettings locate_settings(const LocateRequest& request, const AnchorTable& anchors,
                               const LocateOptionNames& names);

struct LocateSummary {
  std::string ranges_file;
  int anchors = 0;
  int dimension = 0;  ///< coordinates solved for
  std::optional<double> tag_height;
  bool refine = false;
  bool bias = false;
  std::size_t pattern_tags = 0;  ///< tags with a bearing pattern in the bias table
  bool pattern_applied = false;  ///< only tracking has the heading the pattern needs
  std::uint64_t bytes = 0;
  std::uint64_t rows_read = 0;  ///< data lines
  std::uint64_t bad_rows = 0;   ///< skipped with --skip-bad
  std::map<std::string, std::uint64_t> bad_rows_by_reason;
  std::uint64_t rows_outside_window = 0;
  std::uint64_t epochs = 0;  ///< distinct epochs inside the window
  std::uint64_t epochs_outside_window = 0;
  std::uint64_t fixes = 0;  ///< (epoch, tag) groups
  std::uint64_t located = 0;
  std::map<std::string, std::uint64_t> skipped_by_reason;
  std::uint64_t short_ranges = 0;               ///< r < |z_a - Z| (planar solve with known height)
  std::uint64_t clamped_ranges = 0;             ///< range - bias < 0, set to 0
  std::vector<std::string> pairs_without_bias;  ///< "anchor A, tag T"
  std::map<std::string, std::uint64_t> refine_status;
  /// Position error: present when the file has ground truth for the solved coordinates.
  bool has_error = false;
  std::string error_note;        ///< why there is no error when truth came in
  ErrorStatistics error;         ///< of x (refined with --refine)
  ErrorStatistics error_linear;  ///< of x_linear (with --refine)
  std::string mode = "single";   ///< "single", "track" or "smooth"
  SmoothedCovariance smoothed_covariance = SmoothedCovariance::filtered;  ///< with smooth
  bool robust = false;
  std::uint64_t rejected_ranges = 0;  ///< ranges the fixes did not use (robust test or gate)
  std::uint64_t injected_nlos = 0;
  std::optional<NlosInjection> nlos;
  std::uint64_t track_restarts = 0;
  TrackerOptions tracker;
  /// NEES e^T P^-1 e of the fixes with truth, and the fraction inside the 95 % chi-square
  /// bound for n degrees of freedom (5.991 in 2-D, 7.815 in 3-D).
  std::uint64_t nees_count = 0;
  double nees_inside_95 = 0.0;
  double nees_mean = 0.0;

  std::uint64_t skipped() const;
};

/// Reads `ranges`, writes `t,epoch,tag_id,x,y[,z]` (with --refine `x_linear,...`; tracking
/// `vx,vy[,vz]`; always the covariance `cov_xx,cov_xy,cov_yy` (3-D: xx,xy,xz,yy,yz,zz) and
/// `rejected`; with truth `err` and `err_linear`) to `out`: each epoch's rows as soon as the epoch is
/// complete, flushed before every read of the input that may block. Throws what the readers throw
/// (InputError) and std::invalid_argument from the localizer set-up.
LocateSummary locate_stream(const AnchorTable& anchors, IdIndex& tags, const LocateSettings& settings,
                            CsvScanner& ranges, ByteSink& out, BadRowPolicy& policy, const Warn& warn);

/// A few lines for stderr.
std::string format_summary(const LocateSummary& summary);

struct CalibrateSettings {
  /// How the true distance is formed: 3-D |gt - a| with gt_z; else with the tag at
  /// `tag_height`; dimension 2 without a height: horizontal (anchors' z ignored).
  int dimension = 0;
  std::optional<double> tag_height;
  EpochWindow window;
  /// Also fit a BearingPattern per tag to the residuals after the per-pair medians, with the
  /// heading from the ground-truth path (central difference of the tag's neighbouring fixes
  /// with truth, at most pattern_max_gap seconds apart), from the fixes moving faster than
  /// pattern_min_speed (m/s).
  bool pattern = false;
  bool pattern_first_harmonic = false;  ///< also a1, b1 (BearingPatternFitter)
  double pattern_min_speed = TrackerOptions{}.pattern_min_speed;
  double pattern_max_gap = 2.0;
};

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

/// The bias file of a calibration (`dcoupling calibrate`'s standard output, what --bias and
/// locate(bias=...) read): the per-pair rows, then with settings.pattern each tag's pattern rows.
/// Throws std::invalid_argument naming `source` when there were no ranges with ground truth in
/// the window, or a pattern was asked for and none could be fitted.
std::string calibration_table(const CalibrateResult& result, const CalibrateSettings& settings,
                              const AnchorTable& anchors, const IdIndex& tags, const std::string& source);

}  // namespace dcoupling::io
