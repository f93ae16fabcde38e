// Range-only localization throughput: the distance-coupled estimate alone (target >= 10 M/s
// per core for 8 anchors), one epoch through the localizer (subset cache hit, planar with a
// known height, with and without refinement), and a ranges CSV through the whole stream.
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <cmath>

#include "dcoupling/core/random.hpp"
#include "dcoupling/estimation/distance_coupled_estimator.hpp"
#include "dcoupling/io/localization_pipeline.hpp"
#include "dcoupling/io/number_format.hpp"

namespace {

using namespace dcoupling;

Eigen::MatrixXd random_anchors(Rng& rng, int n, int p) {
  Eigen::MatrixXd a(n, p);
  for (int j = 0; j < p; ++j)
    for (int i = 0; i < n; ++i) a(i, j) = rng.uniform(-4.0, 4.0);
  return a;
}

/// Distance sets to cycle through, so nothing is constant-folded.
Eigen::MatrixXd distance_sets(Rng& rng, const Eigen::MatrixXd& anchors, int count) {
  Eigen::MatrixXd d(anchors.cols(), count);
  for (int k = 0; k < count; ++k) {
    Eigen::VectorXd x(anchors.rows());
    for (Eigen::Index i = 0; i < x.size(); ++i) x[i] = rng.uniform(-3.0, 3.0);
    d.col(k) = (anchors.colwise() - x).colwise().norm().transpose();
  }
  return d;
}

// Args: dimension n, anchors p.
void BM_Estimate(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0)), p = static_cast<int>(state.range(1));
  Rng rng(1, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(p)});
  const Eigen::MatrixXd anchors = random_anchors(rng, n, p);
  const DistanceCoupledEstimator estimator(anchors);
  const Eigen::MatrixXd d = distance_sets(rng, anchors, 1024);
  Eigen::VectorXd x(n);
  Eigen::Index k = 0;
  for (auto _ : state) {
    estimator.estimate(d.col(k), x);
    benchmark::DoNotOptimize(x.data());
    benchmark::ClobberMemory();
    k = (k + 1) & 1023;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Estimate)->Args({2, 8})->Args({3, 8})->Args({2, 4})->Args({2, 16})->Args({3, 32});

// One epoch through RangeLocalizer: planar solve with known height, 8 anchors, cache hit.
// Args: refine (0/1).
void BM_LocalizerEpoch(benchmark::State& state) {
  Rng rng(2);
  Eigen::MatrixXd anchors = random_anchors(rng, 3, 8);
  anchors.row(2).setConstant(1.04);
  LocalizerOptions options;
  options.dimension = 2;
  options.tag_height = 0.96;
  options.refine = state.range(0) != 0;
  RangeLocalizer localizer(anchors, options);
  std::vector<std::vector<RangeMeasurement>> epochs(256);
  for (auto& epoch : epochs) {
    const Eigen::Vector3d x(rng.uniform(-3, 3), rng.uniform(-3, 3), 0.96);
    for (int a = 0; a < 8; ++a) epoch.push_back({a, (anchors.col(a) - x).norm() + rng.uniform(-0.05, 0.05)});
  }
  std::size_t k = 0;
  for (auto _ : state) {
    const LocateResult r = localizer.locate(epochs[k]);
    benchmark::DoNotOptimize(r.refined.data());
    k = (k + 1) & 255;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_LocalizerEpoch)->Arg(0)->Arg(1);

struct NullSink final : io::ByteSink {
  std::size_t bytes = 0;
  void write(std::string_view b) override { bytes += b.size(); }
};

/// A recording shaped like data/uwb-planar's mid run: 8 anchors, 3 tags, ground truth.
std::string synthetic_recording(const Eigen::MatrixXd& anchors, int epochs) {
  Rng rng(3);
  std::string csv = "t,epoch,anchor_id,tag_id,range,gt_x,gt_y,gt_z\n";
  char buffer[160];
  for (int e = 0; e < epochs; ++e) {
    Eigen::Vector3d x[3];
    for (auto& xi : x) xi = Eigen::Vector3d(rng.uniform(-3, 3), rng.uniform(-3, 3), 0.96);
    for (int a = 0; a < 8; ++a)
      for (int tag = 0; tag < 3; ++tag) {
        const double r = std::round(((anchors.col(a) - x[tag]).norm() + 0.15) * 100) / 100;
        std::snprintf(buffer, sizeof buffer, "%.3f,%d,%d,%d,%.2f,%.4f,%.4f,%.4f\n", 0.1 * e, e, a, tag, r,
                      x[tag][0], x[tag][1], x[tag][2]);
        csv += buffer;
      }
  }
  return csv;
}

// Parse + group + locate + format, from memory to a null sink: bytes/s of ranges CSV.
void BM_LocateStream(benchmark::State& state) {
  Rng rng(4);
  io::AnchorTable anchors;
  anchors.file = "anchors";
  anchors.positions = random_anchors(rng, 3, 8);
  anchors.positions.row(2).setConstant(1.04);
  for (int a = 0; a < 8; ++a) anchors.ids.intern(std::to_string(a));
  const std::string csv = synthetic_recording(anchors.positions, 20000);  // about 21.5 MB
  io::LocateStreamSettings settings;
  settings.localizer.dimension = 2;
  settings.localizer.tag_height = 0.96;
  for (auto _ : state) {
    io::IdIndex tags;
    io::MemorySource source(csv);
    io::CsvScanner scanner(source, "ranges");
    NullSink sink;
    io::BadRowPolicy policy(false, nullptr);
    const io::LocateSummary s = io::locate_stream(anchors, tags, settings, scanner, sink, policy, nullptr);
    benchmark::DoNotOptimize(s.located);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * csv.size()));
}
BENCHMARK(BM_LocateStream)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
