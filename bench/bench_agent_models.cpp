// The formation step for each agent model (issue: robots): simulate_formation over a fixed
// number of Euler steps, m agents on a ring (n = 2), distance-coupled law, for the single
// integrator (the paper's), the double integrator and the unicycle. Per step, so the three
// are directly comparable; target: double integrator and unicycle within 1.3x of the
// single integrator at m = 1024. Exact ranges use the affine fast path (c), O(m n^2): the
// body's share is largest there; noisy ranges (b), O(m^2 n), are the realistic case.
#include <benchmark/benchmark.h>

#include <cmath>

#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/formation_simulation.hpp"
#include "dcoupling/sim/homing_scenario.hpp"
#include "statistics.hpp"

using namespace dcoupling;

namespace {

constexpr int kSteps = 20;

AgentModel model_of(int which) {
  if (which == 1) return DoubleIntegratorBody{.damping = 3.0 * Eigen::MatrixXd::Identity(2, 2)};
  if (which == 2) return UnicycleBody{.offset = 0.2};
  return {};
}

FormationScenario ring(int m, int which, bool noisy) {
  FormationScenario s;
  s.formation.resize(2, m);
  for (int k = 0; k < m; ++k) {
    const double angle = 6.283185307179586 * k / m;
    s.formation(0, k) = 10.0 * std::cos(angle);
    s.formation(1, k) = 10.0 * std::sin(angle);
  }
  s.law = DistanceCoupledParameters{-1.0 * Eigen::MatrixXd::Identity(2, 2), PairSet::all_pairs()};
  s.start.perturbation = 1.0;
  if (noisy) s.noise = NoiseModel::uniform(0.1);
  s.model = model_of(which);
  if (which == 2) s.start.headings = Eigen::VectorXd::LinSpaced(m, 0.0, 6.0);
  return s;
}

// state.range(0) = m, range(1) = model (0 single, 1 double, 2 unicycle).
void run(benchmark::State& state, bool noisy) {
  const int m = static_cast<int>(state.range(0));
  const FormationScenario scenario = ring(m, static_cast<int>(state.range(1)), noisy);
  const FormationProblem problem = prepare_formation(scenario);
  const Eigen::MatrixXd start = formation_start(scenario, 1);
  SimulationOptions options;
  options.dt = 0.01;
  options.duration = kSteps * options.dt;
  options.converged_below = 0.0;
  for (auto _ : state) {
    const FormationResult r = simulate_formation(problem, start, options, 1);
    benchmark::DoNotOptimize(r.final_W);
  }
  state.counters["step_ns"] =
      benchmark::Counter(static_cast<double>(kSteps) * 1e-9,
                         benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.SetLabel(std::string(scenario.model.name()));
}

void BM_ModelStep_Exact(benchmark::State& state) { run(state, false); }
void BM_ModelStep_Noisy(benchmark::State& state) { run(state, true); }

void sizes(benchmark::internal::Benchmark* b) {
  for (int m : {64, 256, 1024})
    for (int model : {0, 1, 2}) b->Args({m, model});
}

// The homing Euler step of one agent (the paper's single integrator, 3 anchors displaced by a
// rotation of 45 degrees and a translation, as the CLI's long progress test runs it): time per
// step over 10^5 steps; range(0) = 0 exact ranges, 1 uniform noise.
void BM_HomingStep(benchmark::State& state) {
  constexpr int kHomingSteps = 100000;
  HomingScenario s;
  s.believed_anchors = (Eigen::MatrixXd(2, 3) << -5, 5, 0, -5, -5, 5).finished();
  s.world_T_anchor = AffineTransform{rotation_2d(45.0), Eigen::Vector2d(1, 2)};
  s.gain = -5.0 * Eigen::MatrixXd::Identity(2, 2);
  s.pairs = PairSet::all_pairs();
  s.starts = Eigen::Vector2d(3, 4);
  s.targets = Eigen::Vector2d(0, 0);
  if (state.range(0) == 1) s.noise = NoiseModel::uniform(0.05);
  const PreparedHoming prepared = prepare_homing(s);
  SimulationOptions options;
  options.dt = 1e-6;
  options.duration = kHomingSteps * options.dt;
  options.converged_below = 0.0;
  for (auto _ : state) {
    const HomingResult r = simulate_homing(prepared.problem, prepared.agents, options, 1);
    benchmark::DoNotOptimize(r.agents[0].final_V);
  }
  state.counters["step_ns"] =
      benchmark::Counter(static_cast<double>(kHomingSteps) * 1e-9,
                         benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

// One short homing trial with dropouts and p = 8 anchors (the subset estimator tabulates 2^8
// masks): range(0) = 1 with the estimator prepared once (prepare_homing), 0 built in the call,
// as every trial of a sweep paid it before.
void BM_DropoutTrial(benchmark::State& state) {
  HomingScenario s;
  s.believed_anchors.resize(2, 8);
  for (int i = 0; i < 8; ++i)
    s.believed_anchors.col(i) << 10.0 * std::cos(0.785398 * i), 10.0 * std::sin(0.785398 * i);
  s.world_T_anchor = AffineTransform::identity(2);
  s.gain = -2.0 * Eigen::MatrixXd::Identity(2, 2);
  s.pairs = PairSet::all_pairs();
  s.starts = Eigen::Vector2d(3, 4);
  s.targets = Eigen::Vector2d(0, 0);
  s.noise = NoiseModel::uniform(0.05);
  s.noise.dropout = 0.1;
  PreparedHoming prepared = prepare_homing(s);
  if (state.range(0) == 0) prepared.problem.subsets.reset();
  SimulationOptions options;
  options.dt = 0.01;
  options.duration = 1.0;  // 100 steps
  options.converged_below = 0.0;
  for (auto _ : state) {
    const HomingResult r = simulate_homing(prepared.problem, prepared.agents, options, 1);
    benchmark::DoNotOptimize(r.agents[0].final_V);
  }
  state.SetLabel(state.range(0) ? "prepared once" : "built per call");
}

BENCHMARK(BM_HomingStep)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Apply(bench::add_min_max);
BENCHMARK(BM_DropoutTrial)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->Apply(bench::add_min_max);

BENCHMARK(BM_ModelStep_Exact)->Apply(sizes)->Unit(benchmark::kMicrosecond)->Apply(bench::add_min_max);
BENCHMARK(BM_ModelStep_Noisy)->Apply(sizes)->Unit(benchmark::kMillisecond)->Apply(bench::add_min_max);

}  // namespace

BENCHMARK_MAIN();
