// The barrier filter's cost per group step (control/barrier_filter.hpp): the neighbour grid,
// k = 8 nearest, the rows and the active-set QP for every agent, at m = 64, 256, 1024 agents on
// a jammed antipodal swap (everyone heading through the centre, so rows bind), against the
// unfiltered step it guards (the exact distance-coupled formation command, path (c)).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "dcoupling/control/barrier_filter.hpp"
#include "dcoupling/control/formation_controller.hpp"
#include "dcoupling/core/random.hpp"

using namespace dcoupling;

namespace {

struct Swap {
  explicit Swap(int m) : X(2, m), target(2, m), U(2, m) {
    // m agents on a circle of circumference ~ 1 m per agent, targets antipodal, after 60% of the way.
    const double radius = m / 6.283185307179586;
    Rng rng(3, {static_cast<std::uint64_t>(m)});
    for (int k = 0; k < m; ++k) {
      const double a = 6.283185307179586 * k / m;
      X(0, k) = radius * std::cos(a) * 0.4 + rng.uniform(-0.05, 0.05);
      X(1, k) = radius * std::sin(a) * 0.4 + rng.uniform(-0.05, 0.05);
      target.col(k) = -X.col(k) / 0.4;
    }
    options.radius = 0.1;
    options.gamma = 10.0;
    options.neighbours = 8;
  }
  Eigen::MatrixXd X, target, U;
  BarrierFilterOptions options;
};

void BM_BarrierFilterStep(benchmark::State& state) {
  const int m = static_cast<int>(state.range(0));
  Swap s(m);
  BarrierWorkspace ws(2, m, s.options);
  auto none = [](Eigen::Index, Eigen::Index, Eigen::VectorXd&) {};
  auto hold = [](Eigen::Index, auto&& column) { column.setZero(); };
  std::int64_t active = 0;
  for (auto _ : state) {
    s.U = s.target - s.X;
    active += filter_commands(s.options, ws, s.X, s.X, nullptr, none, hold, s.U).constrained;
    benchmark::DoNotOptimize(s.U.data());
  }
  state.counters["agent_steps_per_s"] =
      benchmark::Counter(static_cast<double>(m) * state.iterations(), benchmark::Counter::kIsRate);
  state.counters["active_fraction"] =
      static_cast<double>(active) / (static_cast<double>(m) * state.iterations());
}
BENCHMARK(BM_BarrierFilterStep)->Arg(64)->Arg(256)->Arg(1024);

// Where the filter step goes: the grid and the k-nearest queries alone (no rows, no QP).
void BM_BarrierGridAndNearest(benchmark::State& state) {
  const int m = static_cast<int>(state.range(0));
  Swap s(m);
  BarrierWorkspace ws(2, m, s.options);
  for (auto _ : state) {
    ws.grid.build(s.X, s.X);
    int found = 0;
    for (Eigen::Index i = 0; i < m; ++i)
      found += ws.grid.nearest(s.X, s.X.col(i), i, s.options.neighbours, ws.index.data(), ws.d2.data());
    benchmark::DoNotOptimize(found);
  }
  state.counters["agent_steps_per_s"] =
      benchmark::Counter(static_cast<double>(m) * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_BarrierGridAndNearest)->Arg(64)->Arg(256)->Arg(1024);

// A floor for any filter that constrains k = 8 neighbours per agent: with the neighbour lists
// given (found once, outside the loop: no grid, no search) and no QP, only the k rows
// (-2 e, gamma/2 h) of every agent written. What the 2x target against the exact formation
// step leaves for it (docs/performance.md).
void BM_BarrierRowsFloor(benchmark::State& state) {
  const int m = static_cast<int>(state.range(0));
  Swap s(m);
  const int k = s.options.neighbours;
  BarrierWorkspace ws(2, m, s.options);
  ws.grid.build(s.X, s.X);
  std::vector<int> lists(static_cast<std::size_t>(m) * static_cast<std::size_t>(k), 0);
  for (Eigen::Index i = 0; i < m; ++i) {
    ws.grid.nearest(s.X, s.X.col(i), i, k, ws.index.data(), ws.d2.data());
    std::copy(ws.index.begin(), ws.index.end(), lists.begin() + i * k);
  }
  std::vector<double> rows(3 * static_cast<std::size_t>(k));
  const double D2 = s.options.barrier_distance() * s.options.barrier_distance(), half = 0.5 * s.options.gamma;
  double sink = 0.0;
  for (auto _ : state) {
    for (Eigen::Index i = 0; i < m; ++i) {
      const double xi = s.X(0, i), yi = s.X(1, i);
      for (int l = 0; l < k; ++l) {
        const int j = lists[static_cast<std::size_t>(i * k + l)];
        const double ex = xi - s.X(0, j), ey = yi - s.X(1, j);
        rows[3 * l] = -2.0 * ex;
        rows[3 * l + 1] = -2.0 * ey;
        rows[3 * l + 2] = half * (ex * ex + ey * ey - D2);
      }
      benchmark::DoNotOptimize(rows.data());
      sink += rows[2];
    }
  }
  benchmark::DoNotOptimize(sink);
  state.counters["agent_steps_per_s"] =
      benchmark::Counter(static_cast<double>(m) * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_BarrierRowsFloor)->Arg(64)->Arg(256)->Arg(1024);

void BM_UnfilteredFormationCommand(benchmark::State& state) {
  const int m = static_cast<int>(state.range(0));
  Swap s(m);
  DistanceCoupledFormation law(s.target, -Eigen::MatrixXd::Identity(2, 2), PairSet::all_pairs());
  FormationWorkspace fw(2, m);
  Eigen::MatrixXd estimates(2, m);
  for (auto _ : state) {
    law.estimate_exact(s.X, fw, estimates);
    law.command(estimates, s.U);
    benchmark::DoNotOptimize(s.U.data());
  }
  state.counters["agent_steps_per_s"] =
      benchmark::Counter(static_cast<double>(m) * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_UnfilteredFormationCommand)->Arg(64)->Arg(256)->Arg(1024);

}  // namespace

BENCHMARK_MAIN();
