// Distance-coupled estimate: the paper's literal K(h - b) (O(p^2 n) for all pairs) against
// the stored closed form x = W d^2 + c (O(p n)).
#include <benchmark/benchmark.h>

#include "dcoupling/core/random.hpp"
#include "dcoupling/estimation/distance_coupled_estimator.hpp"
#include "oracles/matrix_form_estimator.hpp"
#include "statistics.hpp"

using namespace dcoupling;

namespace {

struct Instance {
  Eigen::MatrixXd anchors;
  Eigen::VectorXd distances;
};

Instance make_instance(int n, int p) {
  Rng rng(1, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(p)});
  Instance in{Eigen::MatrixXd(n, p), Eigen::VectorXd(p)};
  for (Eigen::Index i = 0; i < in.anchors.size(); ++i) in.anchors(i) = rng.uniform(-10, 10);
  Eigen::VectorXd x(n);
  for (int i = 0; i < n; ++i) x[i] = rng.uniform(-5, 5);
  for (int i = 0; i < p; ++i) in.distances[i] = (x - in.anchors.col(i)).norm() + rng.uniform(-0.1, 0.1);
  return in;
}

void sizes(benchmark::internal::Benchmark* b) {
  for (int n : {2, 3})
    for (int p : {3, 4, 8, 32, 128, 512})
      if (p >= n + 1) b->Args({n, p});
  b->ArgNames({"n", "p"});
  bench::add_min_max(b);
}

void BM_EstimateMatrixForm(benchmark::State& state) {
  const Instance in = make_instance(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  const DistanceCoupledEstimator estimator(in.anchors);
  const oracles::MatrixFormEstimator literal(estimator);
  Eigen::VectorXd h(literal.pair_count()), x(in.anchors.rows());
  for (auto _ : state) {
    literal.estimate(in.distances, h, x);
    benchmark::DoNotOptimize(x.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EstimateMatrixForm)->Apply(sizes);

void BM_EstimateClosedForm(benchmark::State& state) {
  const Instance in = make_instance(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  const DistanceCoupledEstimator estimator(in.anchors);
  Eigen::VectorXd x(in.anchors.rows());
  for (auto _ : state) {
    estimator.estimate(in.distances, x);
    benchmark::DoNotOptimize(x.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EstimateClosedForm)->Apply(sizes);

// The embedded case: fixed-size 2-D position, 8 anchors (a UWB room).
void BM_EstimateClosedForm2DFixed8(benchmark::State& state) {
  const Instance in = make_instance(2, 8);
  const DistanceCoupledEstimator estimator(in.anchors);
  Eigen::Vector2d x;
  for (auto _ : state) {
    estimator.estimate(in.distances, x);
    benchmark::DoNotOptimize(x.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EstimateClosedForm2DFixed8)->Apply(bench::add_min_max);

}  // namespace

BENCHMARK_MAIN();
