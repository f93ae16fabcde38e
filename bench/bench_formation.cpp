// Formation group step (one Euler step X + dt U(X) of all m agents, n = 2) along the three
// paths of formation_controller.hpp, the measurement floor of path (b), and the gradient
// baseline; plus the throughput of the paper's region-of-attraction sweep (fig:multi_rotation).
//   (a) literal K (H - B) from the m x m noisy distance matrix: O(m^3) (m <= 256)
//   (b) noisy distances, closed form per agent x̃_k = W d_k^2 + c: O(m^2 n)
//   (c) exact distances, affine fast path: O(m n^2)
//   floor: only the m(m-1) noisy range measurements, the work (b) cannot skip.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include "dcoupling/control/formation_controller.hpp"
#include "dcoupling/control/gradient_formation.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/formation_simulation.hpp"
#include "dcoupling/studies/parallel.hpp"
#include "oracles/literal_formation_controller.hpp"
#include "statistics.hpp"

using namespace dcoupling;

namespace {

constexpr double kDt = 0.01;
const NoiseModel kNoise = NoiseModel::uniform(0.1);

// m agents on a ring of radius 10, and a state perturbed by U[-1, 1] per coordinate.
struct Group {
  explicit Group(int m)
      : target(2, m), positions(2, m), next(2, m), command(2, m), estimates(2, m), ws(2, m) {
    Rng rng(7, {static_cast<std::uint64_t>(m)});
    for (int k = 0; k < m; ++k) {
      const double angle = 6.283185307179586 * k / m;
      target(0, k) = 10.0 * std::cos(angle);
      target(1, k) = 10.0 * std::sin(angle);
      for (int i = 0; i < 2; ++i) positions(i, k) = target(i, k) + rng.uniform(-1.0, 1.0);
    }
    rngs.reserve(static_cast<std::size_t>(m));
    for (int k = 0; k < m; ++k)
      rngs.emplace_back(3, std::initializer_list<std::uint64_t>{static_cast<std::uint64_t>(k)});
  }
  int m() const { return static_cast<int>(target.cols()); }
  void integrate() { next = positions + kDt * command; }

  Eigen::MatrixXd target, positions, next, command, estimates;
  FormationWorkspace ws;
  std::vector<Rng> rngs;
};

void agent_counts(benchmark::internal::Benchmark* b, int largest) {
  for (int m : {4, 16, 64, 256, 1024, 4096})
    if (m <= largest) b->Arg(m);
  b->ArgName("m")->Unit(benchmark::kMicrosecond);
  bench::add_min_max(b);
}
void all_sizes(benchmark::internal::Benchmark* b) { agent_counts(b, 4096); }
void literal_sizes(benchmark::internal::Benchmark* b) { agent_counts(b, 256); }

void finish(benchmark::State& state, const Group& g) {
  state.SetComplexityN(g.m());
  state.SetItemsProcessed(state.iterations() * g.m());  // agent updates per second
}

// Column k of D: agent k's noisy ranges, drawn exactly as the simulator draws them.
void measure_all(Group& g, Eigen::MatrixXd& distances) {
  for (int k = 0; k < g.m(); ++k)
    measure_agent_distances(g.positions, k, kNoise, g.rngs[static_cast<std::size_t>(k)], distances.col(k));
}

void BM_FormationStep_a_Literal(benchmark::State& state) {
  Group g(static_cast<int>(state.range(0)));
  const DistanceCoupledFormation formation(g.target, -1.0);
  const oracles::LiteralFormationController literal(formation);
  Eigen::MatrixXd distances(g.m(), g.m());
  for (auto _ : state) {
    measure_all(g, distances);
    g.command = literal.command(distances);
    g.integrate();
    benchmark::DoNotOptimize(g.next.data());
    benchmark::ClobberMemory();
  }
  finish(state, g);
}
BENCHMARK(BM_FormationStep_a_Literal)->Apply(literal_sizes)->Complexity();

void BM_FormationStep_b_Measured(benchmark::State& state) {
  Group g(static_cast<int>(state.range(0)));
  const DistanceCoupledFormation formation(g.target, -1.0);
  for (auto _ : state) {
    measured_formation_estimates(formation.formation_estimator(), g.positions, kNoise, g.rngs.data(), g.ws,
                                 g.estimates);
    formation.command(g.estimates, g.command);
    g.integrate();
    benchmark::DoNotOptimize(g.next.data());
    benchmark::ClobberMemory();
  }
  finish(state, g);
}
BENCHMARK(BM_FormationStep_b_Measured)->Apply(all_sizes)->Complexity();

// (b) with 10% range dropouts (and the same noise): each agent's estimate from the ranges that
// arrived (RangeSubsetEstimator: tabulated subsets at m <= 8, downdated full-set sums beyond),
// one extra draw per range. Compare with BM_FormationStep_b_Measured at the same m.
void BM_FormationStep_b_Dropouts(benchmark::State& state) {
  Group g(static_cast<int>(state.range(0)));
  const DistanceCoupledFormation formation(g.target, -1.0);
  const RangeSubsetEstimator subsets(formation.estimator());
  RangeSubsetWorkspace subset_ws(2, g.m());
  NoiseModel noise = kNoise;
  noise.dropout = 0.1;
  g.estimates = g.target;  // an agent with too few ranges holds: start from x̃ = x_eq
  for (auto _ : state) {
    measured_formation_estimates(formation.formation_estimator(), subsets, g.positions, noise, g.rngs.data(),
                                 g.ws, subset_ws, g.estimates);
    formation.command(g.estimates, g.command);
    g.integrate();
    benchmark::DoNotOptimize(g.next.data());
    benchmark::ClobberMemory();
  }
  finish(state, g);
}
BENCHMARK(BM_FormationStep_b_Dropouts)->Apply(all_sizes)->Complexity();

void BM_FormationStep_b_Floor(benchmark::State& state) {
  Group g(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    for (int k = 0; k < g.m(); ++k) {
      measure_agent_distances(g.positions, k, kNoise, g.rngs[static_cast<std::size_t>(k)], g.ws.distances);
      benchmark::DoNotOptimize(g.ws.distances.data());
    }
    benchmark::ClobberMemory();
  }
  finish(state, g);
}
BENCHMARK(BM_FormationStep_b_Floor)->Apply(all_sizes)->Complexity();

void BM_FormationStep_c_Exact(benchmark::State& state) {
  Group g(static_cast<int>(state.range(0)));
  const DistanceCoupledFormation formation(g.target, -1.0);
  for (auto _ : state) {
    formation.estimate_exact(g.positions, g.ws, g.estimates);
    formation.command(g.estimates, g.command);
    g.integrate();
    benchmark::DoNotOptimize(g.next.data());
    benchmark::ClobberMemory();
  }
  finish(state, g);
}
BENCHMARK(BM_FormationStep_c_Exact)->Apply(all_sizes)->Complexity();

void BM_GradientStep_Noisy(benchmark::State& state) {
  Group g(static_cast<int>(state.range(0)));
  const GradientFormation gradient(g.target, 0.01);
  for (auto _ : state) {
    for (int k = 0; k < g.m(); ++k) {
      measure_agent_distances(g.positions, k, kNoise, g.rngs[static_cast<std::size_t>(k)], g.ws.distances);
      gradient.agent_command(g.positions, k, g.ws.distances, g.command.col(k));
    }
    g.integrate();
    benchmark::DoNotOptimize(g.next.data());
    benchmark::ClobberMemory();
  }
  finish(state, g);
}
BENCHMARK(BM_GradientStep_Noisy)->Apply(all_sizes)->Complexity();

void BM_GradientStep_Exact(benchmark::State& state) {
  Group g(static_cast<int>(state.range(0)));
  const GradientFormation gradient(g.target, 0.01);
  for (auto _ : state) {
    gradient.command(g.positions, g.command);
    g.integrate();
    benchmark::DoNotOptimize(g.next.data());
    benchmark::ClobberMemory();
  }
  finish(state, g);
}
BENCHMARK(BM_GradientStep_Exact)->Apply(all_sizes)->Complexity();

// The paper's region-of-attraction sweep (§ formation results, fig:multi_rotation): p = 4,
// the square (+-1, +-1) at the origin, C = -I, X(0) = R(theta) (X_eq + U[-0.1, 0.1]) with theta spread over
// [-2 pi, 2 pi], Euler dt 0.01 for at most 30 s, converged when W < 1e-6, diverged past 1e6.
constexpr int kTrials = 128;

class RegionOfAttractionSweep {
 public:
  RegionOfAttractionSweep() : problem_(prepare_formation(base())), trials_(kTrials, base()) {
    options_.dt = 0.01;
    options_.duration = 30.0;
    options_.converged_below = 1e-6;
    options_.diverged_above = 1e6;
    options_.record_every = 1'000'000;
    for (int i = 0; i < kTrials; ++i) {
      const double theta = -2.0 * 3.141592653589793 + 4.0 * 3.141592653589793 * (i + 0.5) / kTrials;
      auto& rotation = trials_[static_cast<std::size_t>(i)].start.rotation;
      rotation.resize(2, 2);
      rotation << std::cos(theta), -std::sin(theta), std::sin(theta), std::cos(theta);
    }
  }

  /// Runs every trial on `threads` workers; returns the steps taken and counts divergences.
  std::int64_t run(int threads) {
    std::vector<std::int64_t> steps(kTrials);
    parallel_for(kTrials, threads, [&](std::size_t i, int) {
      const FormationResult r = simulate_formation(problem_, formation_start(trials_[i], i), options_, i);
      diverged_[i] = r.status == RunStatus::diverged;
      steps[i] = r.steps;
    });
    std::int64_t total = 0;
    for (auto t : steps) total += t;
    return total;
  }
  double diverged_fraction() const {
    int count = 0;
    for (int d : diverged_) count += d;
    return static_cast<double>(count) / kTrials;
  }

 private:
  static FormationScenario base() {
    FormationScenario s;
    s.formation.resize(2, 4);
    s.formation << 1, -1, -1, 1, 1, 1, -1, -1;
    s.law = DistanceCoupledParameters{-Eigen::MatrixXd::Identity(2, 2)};
    s.start.perturbation = 0.1;
    return s;
  }
  FormationProblem problem_;
  SimulationOptions options_;
  std::vector<FormationScenario> trials_;
  std::vector<int> diverged_ = std::vector<int>(kTrials);
};

// One iteration = kTrials trials on `threads` workers; items/s = trials per second.
void BM_RegionOfAttractionSweep(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  RegionOfAttractionSweep sweep;
  std::int64_t steps = 0;
  for (auto _ : state) steps += sweep.run(threads);
  state.SetItemsProcessed(state.iterations() * kTrials);
  state.counters["diverged_fraction"] = sweep.diverged_fraction();
  state.counters["steps_per_trial"] =
      static_cast<double>(steps) / (static_cast<double>(state.iterations()) * kTrials);
}
// 1 thread, 2 (the speed-up target) and all of the machine's threads.
void sweep_thread_counts(benchmark::internal::Benchmark* b) {
  b->ArgName("threads");
  for (int threads : {1, 2})
    if (threads <= hardware_threads()) b->Arg(threads);
  if (hardware_threads() > 2) b->Arg(hardware_threads());
}
BENCHMARK(BM_RegionOfAttractionSweep)
    ->Apply(sweep_thread_counts)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond)
    ->Apply(bench::add_min_max);

// The speed-up 1 -> 2 threads measured in pairs: each iteration times the sweep on one
// thread and then on two, back to back, so both see the same machine (a shared machine's
// speed drifts by 2x over seconds, which separate benchmarks would turn into the ratio).
// Counter `speedup` = median over the iterations of t(1 thread) / t(2 threads).
void BM_RegionOfAttractionSpeedup(benchmark::State& state) {
  RegionOfAttractionSweep sweep;
  std::vector<double> ratios;
  using Clock = std::chrono::steady_clock;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    sweep.run(1);
    const auto t1 = Clock::now();
    sweep.run(2);
    const auto t2 = Clock::now();
    ratios.push_back(std::chrono::duration<double>(t1 - t0).count() /
                     std::chrono::duration<double>(t2 - t1).count());
  }
  std::sort(ratios.begin(), ratios.end());
  state.counters["speedup"] = ratios[ratios.size() / 2];
}
BENCHMARK(BM_RegionOfAttractionSpeedup)
    ->Iterations(15)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond)
    ->Apply(bench::add_min_max);

}  // namespace

BENCHMARK_MAIN();
