// Range EKF throughput (issue target: >= 1 million ranges per second): one tag on a
// constant-velocity path among 8 planar anchors, 8 noisy ranges per epoch, 10 Hz; items are
// ranges. Also with a bearing pattern, and the robust single-epoch fix with one NLOS range per epoch.
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <vector>

#include "dcoupling/core/random.hpp"
#include "dcoupling/localization/range_tracker.hpp"

namespace {

using namespace dcoupling;

Eigen::MatrixXd room() {
  Eigen::MatrixXd a(3, 8);
  a << -3.42, 0.00, 3.61, 3.60, 3.57, -0.01, -3.47, -3.49,  //
      3.01, 3.01, 2.98, 0.00, -3.01, -2.97, -2.96, -0.01,   //
      1.044, 1.045, 1.046, 1.042, 1.044, 1.044, 1.045, 1.046;
  return a;
}

/// `epochs` epochs of 8 ranges along a circle, noise 3 cm.
std::vector<std::vector<RangeMeasurement>> recording(int epochs, bool nlos) {
  const Eigen::MatrixXd anchors = room();
  Rng rng(9);
  std::vector<std::vector<RangeMeasurement>> out;
  for (int k = 0; k < epochs; ++k) {
    const double s = 0.01 * k;
    const Eigen::Vector3d x(2.0 * std::cos(s), 1.5 * std::sin(s), 0.964);
    std::vector<RangeMeasurement> m;
    for (int a = 0; a < 8; ++a) m.push_back({a, (anchors.col(a) - x).norm() + 0.03 * rng.normal()});
    if (nlos) m[static_cast<std::size_t>(k % 8)].range += 1.0;
    out.push_back(std::move(m));
  }
  return out;
}

void BM_Track(benchmark::State& state) {
  TrackerOptions options;
  options.dimension = 2;
  options.tag_height = 0.964;
  RangeTracker tracker(room(), options);
  const auto epochs = recording(4096, false);
  TrackState track;
  std::size_t k = 0;
  double t = 0;
  for (auto _ : state) {
    const TrackStep step = tracker.update(track, t, epochs[k]);
    benchmark::DoNotOptimize(step.filtered.data());
    t += 0.1;
    k = (k + 1) & 4095;
  }
  state.SetItemsProcessed(state.iterations() * 8);  // ranges
}
BENCHMARK(BM_Track);

// The same with a bearing pattern (heading from the track's velocity, Jacobian through the
// bearing): the per-range extra cost of the pattern.
void BM_TrackWithPattern(benchmark::State& state) {
  TrackerOptions options;
  options.dimension = 2;
  options.tag_height = 0.964;
  RangeTracker tracker(room(), options);
  BearingPattern pattern;
  pattern.coefficients = {-0.013, 0.029, 0.022, -0.029};
  const auto epochs = recording(4096, false);
  TrackState track;
  std::size_t k = 0;
  double t = 0;
  for (auto _ : state) {
    const TrackStep step = tracker.update(track, t, epochs[k], &pattern);
    benchmark::DoNotOptimize(step.filtered.data());
    t += 0.1;
    k = (k + 1) & 4095;
  }
  state.SetItemsProcessed(state.iterations() * 8);  // ranges
}
BENCHMARK(BM_TrackWithPattern);

void BM_RobustFixWithAnOutlier(benchmark::State& state) {
  LocalizerOptions options;
  options.dimension = 2;
  options.tag_height = 0.964;
  RangeLocalizer localizer(room(), options);
  const auto epochs = recording(4096, true);
  std::size_t k = 0;
  for (auto _ : state) {
    const LocateResult r = localizer.locate(epochs[k]);
    benchmark::DoNotOptimize(r.linear.data());
    k = (k + 1) & 4095;
  }
  state.SetItemsProcessed(state.iterations() * 8);
}
BENCHMARK(BM_RobustFixWithAnOutlier);

}  // namespace

BENCHMARK_MAIN();
