#pragma once
/// Constant range bias per (anchor, tag) pair: measured range = true distance + bias.
///
/// UWB two-way ranging reads long by an antenna delay and mounting offset that is nearly
/// constant per pair; the robust estimate from a recording with ground truth is the median
/// of (range - true distance) over its samples.
#include <array>
#include <cstddef>
#include <span>
#include <vector>

#include "dcoupling/localization/range_localizer.hpp"

namespace dcoupling {

/// Range error left after the per-pair constant that depends on where the anchor lies as
/// seen from the tag's body (antenna pattern): with b the bearing of the anchor relative to
/// the tag's heading (counter-clockwise, radians),
///   e(b) = a1 cos b + b1 sin b + a2 cos 2b + b2 sin 2b   (metres),
/// so measured range = true distance + bias(anchor, tag) + e(b). The heading is the
/// direction of the tag's horizontal velocity (a vehicle that drives where it points).
struct BearingPattern {
  /// a1, b1, a2, b2 (metres).
  std::array<double, 4> coefficients{};

  /// The terms cos b, sin b, cos 2b, sin 2b from cos b and sin b.
  static std::array<double, 4> terms(double cos_b, double sin_b) {
    return {cos_b, sin_b, cos_b * cos_b - sin_b * sin_b, 2 * cos_b * sin_b};
  }
  /// e(b) from cos b and sin b (no trigonometric call).
  double at(double cos_b, double sin_b) const {
    const auto t = terms(cos_b, sin_b);
    return coefficients[0] * t[0] + coefficients[1] * t[1] + coefficients[2] * t[2] + coefficients[3] * t[3];
  }
  /// cos b, sin b of the anchor seen from the tag: `to_anchor` is the horizontal unit vector
  /// from the tag to the anchor, `heading` the unit heading; b = angle(to_anchor) - angle(heading).
  static void bearing(double to_anchor_x, double to_anchor_y, double heading_x, double heading_y,
                      double& cos_b, double& sin_b) {
    cos_b = heading_x * to_anchor_x + heading_y * to_anchor_y;
    sin_b = heading_x * to_anchor_y - heading_y * to_anchor_x;
  }
};

class RangeBias {
 public:
  explicit RangeBias(int anchor_count = 0) : anchor_count_(anchor_count) {}

  int anchor_count() const { return anchor_count_; }
  /// anchor in [0, anchor_count), tag >= 0 (an index the caller assigns); bias finite, metres.
  void set(int anchor, int tag, double bias);
  bool has(int anchor, int tag) const;
  /// 0 for a pair without an entry.
  double get(int anchor, int tag) const;
  std::size_t size() const { return entries_; }

  /// Subtracts each pair's bias from the ranges of `tag` in place. A range that would turn
  /// negative becomes 0 (a distance cannot be negative); returns how many were clamped.
  /// Pairs without an entry are left as they are.
  int subtract(int tag, std::span<RangeMeasurement> measurements) const;

  /// The bearing pattern of `tag` (tag >= 0, coefficients finite), on top of the constants.
  void set_pattern(int tag, const BearingPattern& pattern);
  /// Null when `tag` has no pattern.
  const BearingPattern* pattern(int tag) const;
  std::size_t pattern_count() const { return pattern_count_; }

 private:
  double lookup(int anchor, int tag) const;  // NaN = no entry

  int anchor_count_ = 0;
  std::vector<double> bias_;  // [tag * anchor_count + anchor], NaN = no entry
  std::size_t entries_ = 0;
  std::vector<BearingPattern> patterns_;  // [tag]
  std::vector<char> has_pattern_;         // [tag]
  std::size_t pattern_count_ = 0;
};

/// Least-squares fit of one BearingPattern per tag to the residuals left after the
/// per-pair constants: minimises sum (residual - e(b))^2 over the samples added.
/// By default only the second harmonic (a2, b2; a1 = b1 = 0): to first order a tag displaced
/// by delta in the body frame reads every range short by delta . (unit vector to the anchor),
/// a first harmonic in b, so a1, b1 also absorb errors of the ground truth's lever arm and of
/// the heading-yaw offset, and on data/uwb-planar they change sign from one window of the
/// recording to the next while a2, b2 stay put (docs/localization.md).
class BearingPatternFitter {
 public:
  explicit BearingPatternFitter(bool first_harmonic = false) : first_harmonic_(first_harmonic) {}

  /// residual = measured range - true distance - constant bias (metres); cos_b, sin_b of the
  /// sample's bearing (BearingPattern::bearing).
  void add(int tag, double residual, double cos_b, double sin_b);

  struct TagPattern {
    int tag = 0;
    BearingPattern pattern;
    std::size_t samples = 0;
    double rms_before = 0.0;  ///< RMS of the residuals
    double rms_after = 0.0;   ///< RMS of residual - e(b)
  };
  /// One entry per tag with samples whose normal matrix is well conditioned (at least as
  /// many samples as terms, spread in bearing), ordered by tag; `skipped` gets the other tags.
  std::vector<TagPattern> estimate(std::vector<int>* skipped = nullptr) const;

 private:
  struct Sums {
    std::array<double, 16> normal{};  // sum t t^T, row-major 4 x 4
    std::array<double, 4> rhs{};      // sum t residual
    double squares = 0.0;             // sum residual^2
    std::size_t samples = 0;
  };
  bool first_harmonic_ = false;
  std::vector<Sums> sums_;  // [tag]
};

/// Collects (range - true distance) per pair and reports the median.
class BiasCalibrator {
 public:
  explicit BiasCalibrator(int anchor_count) : anchor_count_(anchor_count) {}

  /// residual = measured range - true distance (metres).
  void add(int anchor, int tag, double residual);

  struct PairBias {
    int anchor = 0;
    int tag = 0;
    double bias = 0.0;    ///< median residual
    double spread = 0.0;  ///< median absolute deviation of the residuals about `bias`
    std::size_t samples = 0;
  };
  /// One entry per pair with samples, ordered by (tag, anchor).
  std::vector<PairBias> estimate() const;
  RangeBias table() const;

 private:
  int anchor_count_ = 0;
  std::vector<std::vector<double>> residuals_;  // [tag * anchor_count + anchor]
};

}  // namespace dcoupling
