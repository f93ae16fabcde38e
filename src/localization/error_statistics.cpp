#include "dcoupling/localization/error_statistics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dcoupling {

double quantile_of_sorted(std::span<const double> sorted, double q) {
  if (sorted.empty()) return std::numeric_limits<double>::quiet_NaN();
  const double position = std::clamp(q, 0.0, 1.0) * static_cast<double>(sorted.size() - 1);
  const auto below = static_cast<std::size_t>(std::floor(position));
  const std::size_t above = std::min(below + 1, sorted.size() - 1);
  const double fraction = position - static_cast<double>(below);
  return sorted[below] + fraction * (sorted[above] - sorted[below]);
}

ErrorStatistics summarize_errors(std::vector<double> values) {
  ErrorStatistics s;
  s.count = values.size();
  if (values.empty()) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    s.mean = s.median = s.rmse = s.p95 = s.max = nan;
    return s;
  }
  std::sort(values.begin(), values.end());
  double sum = 0, sum_squares = 0;
  for (double v : values) {
    sum += v;
    sum_squares += v * v;
  }
  const auto n = static_cast<double>(values.size());
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_squares / n);
  s.median = quantile_of_sorted(values, 0.5);
  s.p95 = quantile_of_sorted(values, 0.95);
  s.max = values.back();
  return s;
}

}  // namespace dcoupling
