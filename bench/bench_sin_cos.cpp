// The branch-free sin/cos of the unicycle group step (core/sin_cos.hpp; it lets the step vectorise): ns per
// angle over m angles in a raw array loop, as agent_model_detail::unicycle_points_kernel runs it (compiled
// for AVX-512, AVX2 and the baseline, the processor's chosen at start; and for AVX2 and the baseline only,
// _AVX2), against a std::sin + std::cos pair per angle, and the library kernel itself (ranging_points of m
// unicycles). Headings spread over [-6, 6] rad, the range a formation run turns through.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "dcoupling/control/agent_model.hpp"
#include "dcoupling/core/sin_cos.hpp"
#include "statistics.hpp"

using namespace dcoupling;

namespace {

// The kernel's clones (src/control/agent_model.cpp), and AVX2 at most for comparison.
#if defined(__x86_64__) && !defined(__APPLE__) && !defined(__clang__)
#define BENCH_KERNEL_CLONES \
  __attribute__((target_clones("avx512f", "avx2", "default"), optimize("fp-contract=off")))
#define BENCH_AVX2_CLONES __attribute__((target_clones("avx2", "default")))
#elif defined(__x86_64__) && !defined(__APPLE__)
#define BENCH_KERNEL_CLONES __attribute__((target_clones("avx2", "default")))
#define BENCH_AVX2_CLONES BENCH_KERNEL_CLONES
#else
#define BENCH_KERNEL_CLONES
#define BENCH_AVX2_CLONES
#endif

BENCH_KERNEL_CLONES
void polynomial_loop(const double* angles, double* sines, double* cosines, int m) noexcept {
  for (int k = 0; k < m; ++k) sin_cos_reduced(angles[k], sines[k], cosines[k]);
}

BENCH_AVX2_CLONES
void polynomial_loop_avx2(const double* angles, double* sines, double* cosines, int m) noexcept {
  for (int k = 0; k < m; ++k) sin_cos_reduced(angles[k], sines[k], cosines[k]);
}

void std_loop(const double* angles, double* sines, double* cosines, int m) noexcept {
  for (int k = 0; k < m; ++k) {
    sines[k] = std::sin(angles[k]);
    cosines[k] = std::cos(angles[k]);
  }
}

std::vector<double> headings(int m) {
  std::vector<double> angles(static_cast<std::size_t>(m));
  for (int k = 0; k < m; ++k) angles[static_cast<std::size_t>(k)] = -6.0 + 12.0 * (k + 0.5) / m;
  return angles;
}

void per_angle(benchmark::State& state, int m) {
  state.counters["angle_ns"] =
      benchmark::Counter(static_cast<double>(m) * 1e-9,
                         benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

// range(0) = m; loop: polynomial_loop or polynomial_loop_avx2.
template <void (*loop)(const double*, double*, double*, int) noexcept>
void sin_cos_reduced_loop(benchmark::State& state) {
  const int m = static_cast<int>(state.range(0));
  const std::vector<double> angles = headings(m);
  std::vector<double> sines(angles.size()), cosines(angles.size());
  for (auto _ : state) {
    loop(angles.data(), sines.data(), cosines.data(), m);
    benchmark::DoNotOptimize(sines.data());
    benchmark::DoNotOptimize(cosines.data());
    benchmark::ClobberMemory();
  }
  per_angle(state, m);
}

void BM_SinCosReduced(benchmark::State& state) { sin_cos_reduced_loop<polynomial_loop>(state); }
void BM_SinCosReduced_AVX2(benchmark::State& state) { sin_cos_reduced_loop<polynomial_loop_avx2>(state); }

void BM_StdSinCos(benchmark::State& state) {
  const int m = static_cast<int>(state.range(0));
  const std::vector<double> angles = headings(m);
  std::vector<double> sines(angles.size()), cosines(angles.size());
  for (auto _ : state) {
    std_loop(angles.data(), sines.data(), cosines.data(), m);
    benchmark::DoNotOptimize(sines.data());
    benchmark::DoNotOptimize(cosines.data());
    benchmark::ClobberMemory();
  }
  per_angle(state, m);
}

// The library's unicycle_points_kernel through AgentModel::ranging_points (3 x m states).
void BM_UnicyclePoints(benchmark::State& state) {
  const int m = static_cast<int>(state.range(0));
  const std::vector<double> angles = headings(m);
  const AgentModel model = UnicycleBody{.offset = 0.2};
  Eigen::MatrixXd states(3, m), points(2, m), cos_sin(2, m);
  for (int k = 0; k < m; ++k) states.col(k) << 0.01 * k, -0.02 * k, angles[static_cast<std::size_t>(k)];
  for (auto _ : state) {
    model.ranging_points(states, points, cos_sin);
    benchmark::DoNotOptimize(points.data());
    benchmark::DoNotOptimize(cos_sin.data());
    benchmark::ClobberMemory();
  }
  per_angle(state, m);
}

void sizes(benchmark::internal::Benchmark* b) {
  for (int m : {256, 1024, 4096}) b->Arg(m);
}

BENCHMARK(BM_SinCosReduced)->Apply(sizes)->Unit(benchmark::kMicrosecond)->Apply(bench::add_min_max);
BENCHMARK(BM_SinCosReduced_AVX2)->Apply(sizes)->Unit(benchmark::kMicrosecond)->Apply(bench::add_min_max);
BENCHMARK(BM_StdSinCos)->Apply(sizes)->Unit(benchmark::kMicrosecond)->Apply(bench::add_min_max);
BENCHMARK(BM_UnicyclePoints)->Apply(sizes)->Unit(benchmark::kMicrosecond)->Apply(bench::add_min_max);

}  // namespace

BENCHMARK_MAIN();
