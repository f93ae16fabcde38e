#include "dcoupling/localization/range_bias.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "dcoupling/localization/error_statistics.hpp"

namespace dcoupling {
namespace {

void check_pair(int anchor, int tag, int anchor_count) {
  if (anchor < 0 || anchor >= anchor_count)
    throw std::invalid_argument("bias: expected an anchor index in [0, " + std::to_string(anchor_count - 1) +
                                "], got " + std::to_string(anchor));
  if (tag < 0) throw std::invalid_argument("bias: expected a tag index >= 0, got " + std::to_string(tag));
}

}  // namespace

void RangeBias::set(int anchor, int tag, double bias) {
  check_pair(anchor, tag, anchor_count_);
  if (!std::isfinite(bias))
    throw std::invalid_argument("bias: expected a finite value, got " + std::to_string(bias));
  const std::size_t index = static_cast<std::size_t>(tag) * static_cast<std::size_t>(anchor_count_) +
                            static_cast<std::size_t>(anchor);
  if (index >= bias_.size()) bias_.resize(index + 1, std::numeric_limits<double>::quiet_NaN());
  if (std::isnan(bias_[index])) ++entries_;
  bias_[index] = bias;
}

double RangeBias::lookup(int anchor, int tag) const {
  constexpr double none = std::numeric_limits<double>::quiet_NaN();
  if (anchor < 0 || anchor >= anchor_count_ || tag < 0) return none;
  const std::size_t index = static_cast<std::size_t>(tag) * static_cast<std::size_t>(anchor_count_) +
                            static_cast<std::size_t>(anchor);
  return index < bias_.size() ? bias_[index] : none;
}

bool RangeBias::has(int anchor, int tag) const { return !std::isnan(lookup(anchor, tag)); }

double RangeBias::get(int anchor, int tag) const {
  const double b = lookup(anchor, tag);
  return std::isnan(b) ? 0.0 : b;
}

int RangeBias::subtract(int tag, std::span<RangeMeasurement> measurements) const {
  int clamped = 0;
  for (RangeMeasurement& m : measurements) {
    m.range -= get(m.anchor, tag);
    if (m.range < 0) {
      m.range = 0;
      ++clamped;
    }
  }
  return clamped;
}

void BiasCalibrator::add(int anchor, int tag, double residual) {
  check_pair(anchor, tag, anchor_count_);
  if (!std::isfinite(residual))
    throw std::invalid_argument("bias residual: expected a finite value, got " + std::to_string(residual));
  const std::size_t index = static_cast<std::size_t>(tag) * static_cast<std::size_t>(anchor_count_) +
                            static_cast<std::size_t>(anchor);
  if (index >= residuals_.size()) residuals_.resize(index + 1);
  residuals_[index].push_back(residual);
}

std::vector<BiasCalibrator::PairBias> BiasCalibrator::estimate() const {
  std::vector<PairBias> out;
  std::vector<double> sorted;
  for (std::size_t index = 0; index < residuals_.size(); ++index) {
    if (residuals_[index].empty()) continue;
    sorted = residuals_[index];
    std::sort(sorted.begin(), sorted.end());
    PairBias pair;
    pair.anchor = static_cast<int>(index % static_cast<std::size_t>(anchor_count_));
    pair.tag = static_cast<int>(index / static_cast<std::size_t>(anchor_count_));
    pair.samples = sorted.size();
    pair.bias = quantile_of_sorted(sorted, 0.5);
    for (double& r : sorted) r = std::abs(r - pair.bias);
    std::sort(sorted.begin(), sorted.end());
    pair.spread = quantile_of_sorted(sorted, 0.5);
    out.push_back(pair);
  }
  return out;
}

RangeBias BiasCalibrator::table() const {
  RangeBias bias(anchor_count_);
  for (const PairBias& pair : estimate()) bias.set(pair.anchor, pair.tag, pair.bias);
  return bias;
}

}  // namespace dcoupling
