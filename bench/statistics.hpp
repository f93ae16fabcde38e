#pragma once
// Extra aggregates for --benchmark_repetitions: min and max next to the built-in median,
// so docs/performance.md can show each figure as median [min, max].
#include <benchmark/benchmark.h>

#include <algorithm>
#include <vector>

namespace dcoupling::bench {

inline void add_min_max(benchmark::internal::Benchmark* b) {
  b->ComputeStatistics("min",
                       [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); });
  b->ComputeStatistics("max",
                       [](const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); });
}

}  // namespace dcoupling::bench
