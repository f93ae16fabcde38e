#pragma once
/// The localization pipeline behind `dcoupling locate` and Python's locate(): epochs of
/// ranges in, one FixRecord per located (epoch, tag) and LocateStatistics out. Each fix gets
/// its pair biases subtracted, optional seeded NLOS injected, and a single-epoch fix
/// (RangeLocalizer) or a tracker update (RangeTracker); smoothing waits for finish().
/// Formats are the callers' business: io writes the records as CSV, Python as numpy columns.
///
/// LocateRequest is what a user asks for, one field per option, spelled as the command line's
/// flag with '_' for '-' and as Python's keyword; validate() is the one home of the rules
/// between them.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "dcoupling/localization/error_statistics.hpp"
#include "dcoupling/localization/range_bias.hpp"
#include "dcoupling/localization/range_localizer.hpp"
#include "dcoupling/localization/range_tracker.hpp"
#include "dcoupling/localization/rigid_body_tracker.hpp"
#include "dcoupling/localization/tdoa_localizer.hpp"

namespace dcoupling {

/// The ranges (or, for TDoA, the range differences) of one (epoch, tag).
struct TagFix {
  int tag = 0;
  double t = 0.0;  ///< t of its first row
  int line = 0;    ///< where its first row came from (a file line), for messages
  std::vector<RangeMeasurement> ranges;
  std::vector<TdoaMeasurement> tdoas;  ///< TDoA input (LocateSettings::tdoa)
  bool has_truth = false;
  Eigen::Vector3d truth = Eigen::Vector3d::Zero();
};

struct CompletedEpoch {
  std::int64_t epoch = 0;            ///< the epoch column, or the 0-based count of distinct t
  std::vector<const TagFix*> fixes;  ///< tags in order of first appearance
};

/// The covariance a smoothed fix reports. `rts` is the smoother's own, exact for white range
/// errors; `filtered` keeps the forward filter's: on real UWB ranges the error left after
/// the bias table is correlated over seconds (autocorrelation about 0.5 at 5 s on the
/// committed recording), so the backward pass removes little of it while the RTS
/// covariance shrinks about 2.7-fold and would claim an accuracy the fixes do not have
/// (docs/localization.md). The filtered covariance bounds the smoothed one in the model.
enum class SmoothCovariance { filtered, rts };
const char* to_string(SmoothCovariance c);
/// Tracking with a bearing pattern, below pattern_min_speed: hold the last heading, or
/// apply the per-pair constants only.
enum class PatternBelow { hold, off };
const char* to_string(PatternBelow p);

/// How a caller spells an option in messages: the command line "--smooth-covariance",
/// Python "smooth_covariance". Empty: the option's own name.
using OptionSpelling = std::function<std::string(std::string_view option)>;
/// `option` as `spell` writes it (no spelling: the option's own name).
std::string spelled(const OptionSpelling& spell, std::string_view option);

/// What a user asks `locate` for: one field per option, named as the option
/// (`smooth_covariance` is `--smooth-covariance` and `smooth_covariance=`). Unset optionals
/// are options not given.
struct LocateRequest {
  /// The input is range differences (TdoaMeasurement) instead of ranges.
  bool tdoa = false;
  /// A bias table is given (its rows are the caller's; TDoA has none).
  bool bias = false;
  /// A rigid-body table is given (tag offsets on one platform, the caller's): the tags are
  /// tracked together (RigidBodyTracker); needs track or smooth and a planar solve.
  bool rigid_body = false;
  std::optional<double> height;  ///< known tag height: a planar solve
  int dimension = 0;             ///< 0: the anchors' (2 with a height)
  bool refine = false;
  /// Per-anchor range standard deviations (metres) for the refinement; empty: none.
  std::vector<double> weights;
  double min_flatness = LocalizerOptions{}.min_flatness;
  bool robust = true;
  double robust_threshold = LocalizerOptions{}.robust_threshold;
  std::optional<double> range_sigma;
  bool track = false, smooth = false;
  std::optional<SmoothCovariance> smooth_covariance;  ///< needs smooth; default filtered
  /// Needs smooth: a fixed-lag smoother that writes each fix once its track has a fix this many
  /// seconds later (> 0); unset: the whole track at the end of input.
  std::optional<double> smooth_lag;
  double process_noise = TrackerOptions{}.process_noise;
  double gate = TrackerOptions{}.gate;
  std::optional<double> inject_nlos;                    ///< fraction of ranges given extra NLOS length
  std::optional<std::uint64_t> nlos_seed;               ///< needs inject_nlos; default 1
  std::optional<std::pair<double, double>> nlos_extra;  ///< needs inject_nlos; default 0.5:3
  double pattern_min_speed = TrackerOptions{}.pattern_min_speed;
  PatternBelow pattern_below = PatternBelow::hold;
  bool pattern_jacobian = TrackerOptions{}.pattern_jacobian;

  /// The rules between the options and their ranges, for anchors of `anchor_count` points in
  /// `anchor_dimension` coordinates. Throws InvalidInput whose field is the option's name as
  /// `spell` writes it (other options in the message too).
  void validate(int anchor_count, int anchor_dimension, const OptionSpelling& spell = {}) const;
  /// The seeded injection asked for, if any (defaults filled in).
  std::optional<NlosInjection> nlos() const;
};

/// What a user asks `calibrate` for, one field per option named as the option (as
/// LocateRequest; the epoch window is the caller's).
struct CalibrateRequest {
  int dimension = 0;                      ///< 2: true distances horizontal unless a height; 3; 0: not given
  std::optional<double> height;           ///< the tag height for the true distance (3-D anchors)
  bool pattern = false;                   ///< also fit each tag's bearing pattern (`pattern: heading`)
  std::vector<int> pattern_harmonics{2};  ///< the bearing's harmonics fitted: {2} or {1, 2}
  double pattern_min_speed = TrackerOptions{}.pattern_min_speed;  ///< m/s: the fixes the pattern uses

  /// The rules on the options, for anchors in `anchor_dimension` coordinates: throws
  /// InvalidInput whose field is the option as `spell` writes it.
  void validate(int anchor_dimension, const OptionSpelling& spell = {}) const;
};

/// A request resolved into the components' options (what the pipeline runs with).
struct LocateSettings {
  LocalizerOptions localizer;
  /// Range differences (TagFix::tdoas): TdoaLocalizer fixes (always Gauss-Newton; with
  /// localizer.refine the linear estimate is reported too) or TdoaTracker updates.
  bool tdoa = false;
  const RangeBias* bias = nullptr;  ///< subtracted per (anchor, tag) when set
  /// With track: the tags of this platform tracked as one rigid body (every tag of the input
  /// must be on it: Locator throws std::invalid_argument otherwise).
  const RigidBody* rigid_body = nullptr;
  /// Track each tag with the EKF (RangeTracker) instead of single-epoch fixes; its
  /// dimension, height and flatness come from `localizer`.
  bool track = false;
  /// With track: RTS-smooth each tag's track; the records then come at finish().
  bool smooth = false;
  SmoothCovariance smooth_covariance = SmoothCovariance::filtered;
  /// With smooth: each fix written once its track is this many seconds further (fixed lag).
  std::optional<double> smooth_lag;
  TrackerOptions tracker;
  /// Seeded extra NLOS length added to ranges after bias subtraction (measurements, tests).
  std::optional<NlosInjection> nlos;

  /// What the trackers run with: `tracker` with the solve's geometry (dimension, height,
  /// flatness) taken from `localizer`.
  TrackerOptions tracker_options() const;
  /// What the single-epoch TDoA localizer runs with: the localizer's geometry, range sigma and
  /// robust test.
  TdoaOptions tdoa_options() const;
};

/// request.validate(), then the settings (bias left for the caller).
LocateSettings resolve(const LocateRequest& request, int anchor_count, int anchor_dimension,
                       const OptionSpelling& spell = {});

/// One located (epoch, tag).
struct FixRecord {
  double t = 0.0;
  std::int64_t epoch = 0;
  int tag = 0;
  SolvedPosition x;         ///< refined with refine, filtered or smoothed when tracking
  SolvedPosition x_linear;  ///< with refine: the linear estimate (else empty)
  SolvedPosition velocity;  ///< tracking (else empty)
  PositionCovariance cov;   ///< of x
  int rejected = 0;         ///< ranges not used (robust test or gate)
  /// Single-epoch: what the robust test found; which ranges it rejected are used_mask's clear bits.
  RobustVerdict robust = RobustVerdict::not_tested;
  std::uint64_t used_mask = 0;  ///< single-epoch: bit a set when anchor a's range was used
  /// Single-epoch ranges: bit a set when anchor a reported (measured_mask & ~used_mask: rejected).
  std::uint64_t measured_mask = 0;
  /// Single-epoch TDoA: the anchors of the difference the robust test rejected (else -1).
  int rejected_tdoa_a = -1, rejected_tdoa_b = -1;
  bool has_truth = false;   ///< err / err_linear valid (truth for the solved coordinates)
  double err = 0.0, err_linear = 0.0;
};

struct LocateStatistics {
  int anchors = 0;
  int dimension = 0;  ///< coordinates solved for
  std::optional<double> tag_height;
  bool refine = false;
  bool bias = false;
  std::size_t pattern_tags = 0;  ///< tags with a bearing pattern in the bias table
  bool pattern_applied = false;  ///< only tracking has the heading the pattern needs
  std::uint64_t fixes = 0;       ///< (epoch, tag) groups
  std::uint64_t located = 0;
  std::map<std::string, std::uint64_t> skipped_by_reason;
  std::uint64_t short_ranges = 0;    ///< r < |z_a - Z| (planar solve with known height)
  std::uint64_t clamped_ranges = 0;  ///< range - bias < 0, set to 0
  std::map<std::string, std::uint64_t> refine_status;
  /// Position error: when the input has ground truth for the solved coordinates.
  bool has_error = false;
  ErrorStatistics error;                                            ///< of x (refined with refine)
  ErrorStatistics error_linear;                                     ///< of x_linear (with refine)
  std::string mode = "single";                                      ///< "single", "track" or "smooth"
  bool tdoa = false;                                                ///< range differences in
  SmoothCovariance smooth_covariance = SmoothCovariance::filtered;  ///< with smooth
  std::optional<double> smooth_lag;                                 ///< with smooth: the fixed lag (s)
  bool robust = false;
  std::uint64_t rejected_ranges = 0;  ///< ranges the fixes did not use (robust test or gate)
  /// Single-epoch robust fixes by RobustVerdict (consistent, rejected, unexplained).
  std::map<std::string, std::uint64_t> robust_verdicts;
  std::uint64_t injected_nlos = 0;
  std::optional<NlosInjection> nlos;
  int rigid_body_tags = 0;  ///< tags on the rigid body (0: tags tracked one by one)
  std::uint64_t track_restarts = 0;
  std::uint64_t track_resets = 0;  ///< tracks restarted because time went backwards
  /// Tracking: the mean normalised innovation nu^2 / S of the ranges inside the gate, and how
  /// many (on data/uwb-planar 0.21-0.24 with a bias table, 1.0-1.2 without).
  double innovation_mean = 0.0;
  std::uint64_t innovation_count = 0;
  /// Tracking without a bias table, with innovation_mean above kUncalibratedInnovation: the
  /// ranges look biased, and a track on them does worse than single-epoch fixes.
  bool looks_uncalibrated() const;
  TrackerOptions tracker;
  /// NEES e^T P^-1 e of the fixes with truth, and the fraction inside the 95 % chi-square
  /// bound for n degrees of freedom (5.991 in 2-D, 7.815 in 3-D).
  std::uint64_t nees_count = 0;
  double nees_inside_95 = 0.0;
  double nees_mean = 0.0;

  std::uint64_t skipped() const;
};

/// The innovation_mean above which tracked ranges without a bias table look uncalibrated:
/// on data/uwb-planar calibrated ranges give 0.21-0.24 (the default range sigma 0.12 m is
/// generous), raw ranges 1.0-1.2 (their per-pair biases of 0.1-0.3 m).
inline constexpr double kUncalibratedInnovation = 0.5;

/// What the pipeline tells its caller besides records; any may be empty.
struct LocateEvents {
  std::function<void(const FixRecord&)> record;
  /// A fix not located: its status and why, in words.
  std::function<void(const TagFix&, std::int64_t epoch, LocateStatus, const std::string& why)> skipped;
  /// The first range of a pair the bias table has no entry for (used uncorrected).
  std::function<void(int anchor, int tag)> missing_bias;
  /// Tracking: a tag's fix earlier than its previous one (`previous_t`). May throw to refuse
  /// the input; when it returns (or is empty) the tag's track restarts from this fix.
  std::function<void(const TagFix&, std::int64_t epoch, double previous_t)> time_backwards;
};

/// One run over a stream of epochs. anchors: d x p (metres); `truth_dimension` is how many
/// coordinates the input's truth has (0 none, 2, 3): errors are scored when it covers the
/// solved ones. Throws std::invalid_argument from the localizer set-up.
class Locator {
 public:
  Locator(const Eigen::MatrixXd& anchors, const LocateSettings& settings, int truth_dimension,
          LocateEvents events);
  ~Locator();
  Locator(const Locator&) = delete;
  Locator& operator=(const Locator&) = delete;

  int dimension() const;
  /// Every fix of the epoch: records as they are located (at finish() when smoothing).
  void add(const CompletedEpoch& epoch);
  /// The smoothing pass (when asked for) and the statistics.
  const LocateStatistics& finish();
  const LocateStatistics& statistics() const;

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dcoupling
