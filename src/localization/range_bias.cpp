#include "dcoupling/localization/range_bias.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/localization/error_statistics.hpp"

namespace dcoupling {
namespace {

void check_pair(int anchor, int tag, int anchor_count) {
  if (anchor < 0 || anchor >= anchor_count)
    throw InvalidInput("bias", "an anchor index in [0, " + value_text(anchor_count - 1) + "]",
                       value_text(anchor));
  if (tag < 0) throw InvalidInput("bias", "a tag index >= 0", value_text(tag));
}

}  // namespace

void RangeBias::set(int anchor, int tag, double bias) {
  check_pair(anchor, tag, anchor_count_);
  if (!std::isfinite(bias)) throw InvalidInput("bias", "a finite value", value_text(bias));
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
  if (!std::isfinite(residual)) throw InvalidInput("bias residual", "a finite value", value_text(residual));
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

void RangeBias::set_pattern(int tag, const BearingPattern& pattern) {
  if (tag < 0) throw InvalidInput("bias", "a tag index >= 0", value_text(tag));
  for (double c : pattern.coefficients)
    if (!std::isfinite(c)) throw InvalidInput("bias pattern", "finite coefficients", value_text(c));
  const auto index = static_cast<std::size_t>(tag);
  if (index >= patterns_.size()) {
    patterns_.resize(index + 1);
    has_pattern_.resize(index + 1, 0);
  }
  if (!has_pattern_[index]) ++pattern_count_;
  has_pattern_[index] = 1;
  patterns_[index] = pattern;
}

const BearingPattern* RangeBias::pattern(int tag) const {
  if (tag < 0 || static_cast<std::size_t>(tag) >= patterns_.size() ||
      !has_pattern_[static_cast<std::size_t>(tag)])
    return nullptr;
  return &patterns_[static_cast<std::size_t>(tag)];
}

void BearingPatternFitter::add(int tag, double residual, double cos_b, double sin_b) {
  if (tag < 0) throw InvalidInput("pattern", "a tag index >= 0", value_text(tag));
  if (!std::isfinite(residual) || !std::isfinite(cos_b) || !std::isfinite(sin_b))
    throw InvalidInput(
        "pattern sample", "finite values",
        "residual " + value_text(residual) + ", cos " + value_text(cos_b) + ", sin " + value_text(sin_b));
  const auto index = static_cast<std::size_t>(tag);
  if (index >= sums_.size()) sums_.resize(index + 1);
  Sums& s = sums_[index];
  const auto t = BearingPattern::terms(cos_b, sin_b);
  for (std::size_t i = 0; i < 4; ++i) {
    for (std::size_t j = 0; j < 4; ++j) s.normal[4 * i + j] += t[i] * t[j];
    s.rhs[i] += t[i] * residual;
  }
  s.squares += residual * residual;
  ++s.samples;
}

std::vector<BearingPatternFitter::TagPattern> BearingPatternFitter::estimate(
    std::vector<int>* skipped) const {
  std::vector<TagPattern> out;
  for (std::size_t tag = 0; tag < sums_.size(); ++tag) {
    const Sums& s = sums_[tag];
    if (s.samples == 0) continue;
    const Eigen::Matrix4d normal =
        Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(s.normal.data());
    const Eigen::Vector4d rhs = Eigen::Map<const Eigen::Vector4d>(s.rhs.data());
    // The terms fitted: all four, or the second harmonic alone (a1 = b1 = 0).
    const int first = first_harmonic_ ? 0 : 2, terms = 4 - first;
    const Eigen::MatrixXd block = normal.bottomRightCorner(terms, terms);
    // Each term has mean square about 1/2 over spread bearings; a normal matrix whose
    // smallest eigenvalue is below 1e-6 of the samples cannot separate the terms.
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(block, Eigen::EigenvaluesOnly);
    if (s.samples < static_cast<std::size_t>(terms) ||
        !(eigen.eigenvalues()[0] > 1e-6 * static_cast<double>(s.samples))) {
      if (skipped) skipped->push_back(static_cast<int>(tag));
      continue;
    }
    Eigen::Vector4d c = Eigen::Vector4d::Zero();
    c.tail(terms) = block.ldlt().solve(rhs.tail(terms));
    TagPattern p;
    p.tag = static_cast<int>(tag);
    for (int i = 0; i < 4; ++i) p.pattern.coefficients[static_cast<std::size_t>(i)] = c[i];
    p.samples = s.samples;
    const double count = static_cast<double>(s.samples);
    p.rms_before = std::sqrt(s.squares / count);
    // sum (r - t^T c)^2 = sum r^2 - 2 c^T sum t r + c^T N c
    p.rms_after = std::sqrt(std::max(0.0, s.squares - 2 * c.dot(rhs) + c.dot(normal * c)) / count);
    out.push_back(p);
  }
  return out;
}

RangeBias BiasCalibrator::table() const {
  RangeBias bias(anchor_count_);
  for (const PairBias& pair : estimate()) bias.set(pair.anchor, pair.tag, pair.bias);
  return bias;
}

}  // namespace dcoupling
