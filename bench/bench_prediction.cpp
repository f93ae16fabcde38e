// The prediction of a large formation (it must stay affordable as groups grow): what `dcoupling check`
// computes after loading, for 2-D distance-coupled groups, C = -5 I, at a rotated start equilibrium: the
// linearisation (reduced beyond n m = 400: affine fields and I ⊗ C L(Y)), the integrator check at RK4 dt 0.01
// and the sampled-data verdict with its margins (period 0.01, delay 1). Targets: 1000 double integrators
// under 2 s, 10 000 single integrators under 10 s (docs/performance.md). The dense solve is timed beside it
// where it fits (200 agents).
#include <benchmark/benchmark.h>

#include <Eigen/Core>

#include "dcoupling/analysis/formation_linearization.hpp"
#include "dcoupling/control/formation_controller.hpp"
#include "dcoupling/core/random.hpp"
#include "dcoupling/geometry/transform.hpp"

namespace {

using namespace dcoupling;

Eigen::MatrixXd random_shape(int m) {
  Rng rng(26, {static_cast<std::uint64_t>(m)});
  Eigen::MatrixXd X(2, m);
  for (Eigen::Index k = 0; k < X.size(); ++k) X(k) = rng.uniform(-100, 100);
  return X;
}

AgentModel body(bool double_integrator) {
  if (double_integrator) return DoubleIntegratorBody{.damping = Eigen::MatrixXd::Identity(2, 2)};
  return {};
}

// state.range(0): agents; range(1): 1 for a double integrator. Includes building the law
// (the estimator's W for all pairs), as `check` does.
void BM_FormationPrediction(benchmark::State& state) {
  const int m = static_cast<int>(state.range(0));
  const AgentModel model = body(state.range(1) != 0);
  const Eigen::MatrixXd X = random_shape(m);
  const Eigen::MatrixXd start = rotation_2d(2.0) * X;
  for (auto _ : state) {
    const FormationLawVariant law = DistanceCoupledFormation(X, -5.0);
    const auto prediction =
        predict_formation(law, start, Integrator::rk4, 0.01, model, SampledControl{0.01, 1});
    benchmark::DoNotOptimize(prediction->sampled->spectral_radius);
    state.counters["largest_re"] = prediction->deciding().largest_transverse_real_part;
    state.counters["reduced"] = prediction->deciding().reduced ? 1 : 0;
  }
}
BENCHMARK(BM_FormationPrediction)
    ->Args({200, 0})
    ->Args({200, 1})
    ->Args({1000, 1})
    ->Args({1000, 0})
    ->Args({10000, 0})
    ->Args({10000, 1})
    ->Unit(benchmark::kMillisecond);

// The same with the law built once, outside the timing: the prediction alone.
void BM_PredictionOnly(benchmark::State& state) {
  const int m = static_cast<int>(state.range(0));
  const AgentModel model = body(state.range(1) != 0);
  const Eigen::MatrixXd X = random_shape(m);
  const Eigen::MatrixXd start = rotation_2d(2.0) * X;
  const FormationLawVariant law = DistanceCoupledFormation(X, -5.0);
  for (auto _ : state) {
    const auto prediction =
        predict_formation(law, start, Integrator::rk4, 0.01, model, SampledControl{0.01, 1});
    benchmark::DoNotOptimize(prediction->sampled->spectral_radius);
  }
}
BENCHMARK(BM_PredictionOnly)
    ->Args({200, 0})
    ->Args({1000, 1})
    ->Args({10000, 0})
    ->Args({10000, 1})
    ->Unit(benchmark::kMillisecond);

// The two linearisations side by side at a size both reach (the dense one is O((n m)³)).
void BM_LinearizationDenseVsReduced(benchmark::State& state) {
  const int m = static_cast<int>(state.range(0));
  const bool reduced = state.range(1) != 0;
  const Eigen::MatrixXd X = random_shape(m);
  const DistanceCoupledFormation law(X, -5.0);
  const Eigen::MatrixXd at = rotation_2d(2.0) * X;
  for (auto _ : state) {
    const FormationLinearization lin =
        reduced ? linearize_reduced(law, at) : linearize_formation(FormationLawVariant(law), at);
    benchmark::DoNotOptimize(lin.largest_transverse_real_part);
  }
}
BENCHMARK(BM_LinearizationDenseVsReduced)->Args({200, 0})->Args({200, 1})->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
