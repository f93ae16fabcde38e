#pragma once
/// Constant range bias per (anchor, tag) pair: measured range = true distance + bias.
///
/// UWB two-way ranging reads long by an antenna delay and mounting offset that is nearly
/// constant per pair; the robust estimate from a recording with ground truth is the median
/// of (range - true distance) over its samples.
#include <cstddef>
#include <span>
#include <vector>

#include "dcoupling/localization/range_localizer.hpp"

namespace dcoupling {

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

 private:
  double lookup(int anchor, int tag) const;  // NaN = no entry

  int anchor_count_ = 0;
  std::vector<double> bias_;  // [tag * anchor_count + anchor], NaN = no entry
  std::size_t entries_ = 0;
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
