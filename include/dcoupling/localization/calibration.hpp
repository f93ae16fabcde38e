#pragma once
/// calibrate's pipeline over assembled epochs, as Locator is locate's: each fix with ground
/// truth gives (range - true distance) per (anchor, tag); finish() takes the per-pair medians
/// (BiasCalibrator) and, asked for, fits each tag's bearing pattern on what they leave. No
/// formats: the ranges CSV, its header's errors and the bias table are io's
/// (io/localization_pipeline.hpp: calibrate_records, calibration_table).
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "dcoupling/localization/locate_pipeline.hpp"
#include "dcoupling/localization/range_bias.hpp"

namespace dcoupling {

/// How the true distance to an anchor is formed from a fix's truth.
enum class CalibrationTruth {
  horizontal,  ///< in the plane (2-D anchors, or a planar calibration of 3-D ones)
  with_gt_z,   ///< 3-D, the fix's own z
  with_height  ///< 3-D, the tag at CalibrationOptions::tag_height
};

struct CalibrationOptions {
  CalibrationTruth truth = CalibrationTruth::horizontal;
  std::optional<double> tag_height;  ///< with_height: the tag's z
  /// The bearing pattern: the heading from the ground-truth path (central difference of the
  /// tag's neighbouring fixes with truth, at most pattern_max_gap seconds apart), from the
  /// fixes moving faster than pattern_min_speed (m/s).
  bool pattern = false;
  bool pattern_first_harmonic = false;  ///< also a1, b1 (BearingPatternFitter)
  double pattern_min_speed = TrackerOptions{}.pattern_min_speed;
  double pattern_max_gap = 2.0;
};

struct Calibration {
  std::vector<BiasCalibrator::PairBias> pairs;
  std::vector<BearingPatternFitter::TagPattern> patterns;  ///< with options.pattern
  std::vector<int> pattern_skipped;  ///< tags without enough moving samples spread in bearing
  std::uint64_t rows_used = 0, rows_without_truth = 0;
};

class Calibrator {
 public:
  /// anchors: n x p (n = 2 or 3).
  Calibrator(Eigen::MatrixXd anchors, CalibrationOptions options);
  void add(const CompletedEpoch& epoch);
  Calibration finish();

 private:
  // A fix with truth kept for the bearing pattern: its time, true position and its residuals.
  struct KeptFix {
    double t;
    Eigen::Vector2d truth;
    std::size_t first, count;  // into residuals_
  };
  void fit_bearing_patterns(const RangeBias& constants);

  Eigen::MatrixXd anchors_;
  CalibrationOptions options_;
  BiasCalibrator calibrator_;
  std::vector<std::vector<KeptFix>> kept_;         // per tag, with the pattern
  std::vector<std::pair<int, double>> residuals_;  // (anchor, range - true distance)
  Calibration result_;
};

}  // namespace dcoupling
