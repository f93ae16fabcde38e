#pragma once
/// Summary statistics of position errors (or any non-negative sample).
#include <cstddef>
#include <span>
#include <vector>

namespace dcoupling {

struct ErrorStatistics {
  std::size_t count = 0;
  double mean = 0.0;
  double median = 0.0;
  double rmse = 0.0;  ///< sqrt(mean of squares)
  double p95 = 0.0;   ///< 95th percentile
  double max = 0.0;
};

/// Quantile q in [0, 1] of sorted values, interpolating linearly between order statistics
/// at position q (n - 1) (numpy's default). NaN for an empty sample.
double quantile_of_sorted(std::span<const double> sorted, double q);

/// values in any order (taken by value: sorted here). An empty sample gives count 0 and
/// NaN for the rest.
ErrorStatistics summarize_errors(std::vector<double> values);

}  // namespace dcoupling
