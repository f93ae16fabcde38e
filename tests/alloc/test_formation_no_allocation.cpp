// The formation hot paths never allocate: commands (paths b and c, gradient), Kabsch on
// preallocated buffers, and the simulator's step loop. Eigen's heap buffers come from
// std::malloc, not operator new, so this file interposes malloc/calloc/realloc in the test
// binary (forwarding to glibc) and counts those calls; operator new lands there too. Skipped
// under AddressSanitizer, which owns malloc.
#include <gtest/gtest.h>

#include <atomic>
#include <cstddef>
#include <vector>

#include "dcoupling/control/formation_controller.hpp"
#include "dcoupling/control/gradient_formation.hpp"
#include "dcoupling/geometry/kabsch.hpp"
#include "dcoupling/sim/formation_loop.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/formation_simulation.hpp"
#include "formation_law_fixtures.hpp"
#include "toy_body.hpp"
#include "toy_law.hpp"

#include "allocation_counter.hpp"

namespace {
long allocations() { return static_cast<long>(dcoupling::testing::allocation_count()); }
}  // namespace
#define DCOUPLING_COUNT_MALLOC (dcoupling::testing::allocation_counting())

using namespace dcoupling;

namespace {

int* volatile g_sink = nullptr;

Eigen::MatrixXd random_matrix(Rng& rng, int rows, int cols, double scale = 1.0) {
  Eigen::MatrixXd m(rows, cols);
  for (int j = 0; j < cols; ++j)
    for (int i = 0; i < rows; ++i) m(i, j) = rng.uniform(-scale, scale);
  return m;
}

#define SKIP_WITHOUT_COUNTER() \
  if (!DCOUPLING_COUNT_MALLOC) \
  GTEST_SKIP() << "malloc cannot be counted in this build (sanitizer or not glibc)"

// Records the allocation count at every sample, into storage reserved up front.
class AllocationProbe : public FormationObserver {
 public:
  explicit AllocationProbe(std::size_t capacity) { counts.reserve(capacity); }
  void on_sample(double, const Eigen::MatrixXd&, const Eigen::MatrixXd*, double) override {
    counts.push_back(allocations());
  }
  std::vector<long> counts;
};

Eigen::MatrixXd ring(int n, int m) {
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(n, m);
  for (int k = 0; k < m; ++k) {
    X(0, k) = 10 * std::cos(6.283185307179586 * k / m);
    X(1, k) = 10 * std::sin(6.283185307179586 * k / m);
    if (n > 2) X(2, k) = (k % 3) - 1.0;
  }
  return X;
}

}  // namespace

TEST(FormationNoAllocation, MallocCounterSeesEigenAndNewAllocations) {
  SKIP_WITHOUT_COUNTER();
  const long before = allocations();
  Eigen::VectorXd v(100);
  v.setZero();
  g_sink = new int(3);
  delete g_sink;
  EXPECT_GE(allocations() - before, 2);
}

TEST(FormationNoAllocation, CommandsAndKabschOnPreallocatedBuffers) {
  SKIP_WITHOUT_COUNTER();
  for (int n : {2, 3}) {
    for (int m : {n + 1, 12, 40}) {
      Rng rng(51, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(m)});
      const Eigen::MatrixXd Xeq = ring(n, m);
      const DistanceCoupledFormation dc(Xeq, random_matrix(rng, n, n, 3.0));
      const GradientFormation gradient(Xeq, 0.01);
      const Eigen::MatrixXd X = Xeq + random_matrix(rng, n, m, 2.0);
      FormationWorkspace ws(n, m);
      KabschAligner aligner(n, m);
      Eigen::MatrixXd estimates(n, m), U(n, m);
      std::vector<Rng> rngs(static_cast<std::size_t>(m), Rng(1));
      const NoiseModel noise = NoiseModel::gaussian(0.1);
      const long before = allocations();
      dc.estimate_exact(X, ws, estimates);
      dc.command(estimates, U);
      measured_formation_estimates(dc.formation_estimator(), X, noise, rngs.data(), ws, estimates);
      dc.command(estimates, U);
      gradient.command(X, U);
      for (int k = 0; k < m; ++k) {
        measure_agent_distances(X, k, noise, rngs[static_cast<std::size_t>(k)], ws.distances);
        gradient.agent_command(X, k, ws.distances, U.col(k));
      }
      const double W = aligner.formation_error(X, Xeq);
      EXPECT_EQ(allocations() - before, 0) << "n=" << n << " m=" << m;
      EXPECT_GT(W, 0.0);
    }
  }
  // Kabsch in higher dimensions too (the LU for the determinant sign is preallocated).
  Rng rng(52);
  KabschAligner aligner(6, 9);
  const Eigen::MatrixXd P = random_matrix(rng, 6, 9), Q = random_matrix(rng, 6, 9);
  const long before = allocations();
  aligner.align(P, Q);
  EXPECT_EQ(allocations() - before, 0);
}

TEST(FormationNoAllocation, SimulatorStepLoop) {
  SKIP_WITHOUT_COUNTER();
  for (int n : {2, 3}) {
    for (const std::string_view law : dcoupling::testing::kBothLaws) {
      for (bool noisy : {false, true}) {
        for (Integrator integrator : {Integrator::euler, Integrator::rk4}) {
          FormationScenario s;
          s.formation = ring(n, 16);
          s.law = dcoupling::testing::law_named(law, -5.0 * Eigen::MatrixXd::Identity(n, n), 0.001);
          s.start.perturbation = 1.0;
          if (noisy) s.noise = NoiseModel::uniform(0.1);
          SimulationOptions o;
          o.integrator = integrator;
          o.dt = 0.01;
          o.duration = 0.5;
          o.converged_below = 0.0;
          AllocationProbe probe(100);
          simulate_formation(prepare_formation(s), formation_start(s, 1), o, 1, &probe);
          ASSERT_EQ(probe.counts.size(), 51u);
          // Between consecutive samples lies exactly one loop iteration; the last sample is
          // the final state, recorded after the loop.
          for (std::size_t i = 1; i + 1 < probe.counts.size(); ++i)
            ASSERT_EQ(probe.counts[i] - probe.counts[i - 1], 0)
                << "step " << i << " n=" << n << " " << law << (noisy ? " noisy " : " exact ")
                << to_string(integrator);
        }
      }
    }
  }
}

// The whole run without an observer: 2N steps allocate exactly as often as N steps (set-up
// and result are the same; the loop adds nothing), for every law, path and integrator.
// (Homing runs: tests/alloc/test_no_allocation.cpp.)
namespace {

// Allocations of one whole run of `duration` s (dt 0.01, never converging early).
template <class Problem>
long whole_run_allocations(const Problem& problem, const Eigen::MatrixXd& start, Integrator integrator,
                           double duration) {
  SimulationOptions o;
  o.integrator = integrator;
  o.dt = 0.01;
  o.duration = duration;
  o.converged_below = 0.0;
  const long before = allocations();
  const FormationResult r = simulate_formation(problem, start, o, 4);
  const long used = allocations() - before;
  EXPECT_EQ(r.steps, static_cast<std::int64_t>(duration / 0.01 + 0.5));
  return used;
}

long formation_run_allocations(std::string_view law, NoiseModel noise, bool fast_path, Integrator integrator,
                               double duration, int agents = 12) {
  FormationScenario s;
  s.formation = ring(2, agents);
  s.law = dcoupling::testing::law_named(law, -2.0 * Eigen::MatrixXd::Identity(2, 2), 0.001);
  s.start.perturbation = 0.5;
  s.noise = noise;
  FormationProblem problem = prepare_formation(s);
  if (!fast_path && noise.is_ideal()) problem.noise = dcoupling::testing::exact_ranges_measured_per_agent();
  return whole_run_allocations(problem, formation_start(s, 2), integrator, duration);
}

}  // namespace

TEST(FormationNoAllocation, WholeRunsAllocateNothingPerStep) {
  SKIP_WITHOUT_COUNTER();
  for (Integrator integrator : {Integrator::euler, Integrator::rk4}) {
    for (NoiseModel noise : {NoiseModel::exact(), NoiseModel::uniform(0.1), NoiseModel::gaussian(0.05)}) {
      // (c) fast path, (b) measured path (forced even with exact distances), gradient.
      for (bool fast : {true, false})
        EXPECT_EQ(formation_run_allocations(DistanceCoupledFormation::name, noise, fast, integrator, 1.0),
                  formation_run_allocations(DistanceCoupledFormation::name, noise, fast, integrator, 0.5))
            << noise.name() << (fast ? " fast" : " measured") << " " << to_string(integrator);
      EXPECT_EQ(formation_run_allocations(GradientFormation::name, noise, true, integrator, 1.0),
                formation_run_allocations(GradientFormation::name, noise, true, integrator, 0.5))
          << "gradient " << noise.name() << " " << to_string(integrator);
    }
  }
}

// Dropouts and outliers: the restricted estimates (downdated at m = 12, tabulated subsets at
// m = 6) and the gradient's dropped edges allocate nothing per step either.
TEST(FormationNoAllocation, RangeFaultsAllocateNothingPerStep) {
  SKIP_WITHOUT_COUNTER();
  NoiseModel noise = NoiseModel::uniform(0.05);
  noise.dropout = 0.3;
  noise.outlier_probability = 0.1;
  noise.outlier_low = 0.5;
  noise.outlier_high = 2.0;
  for (Integrator integrator : {Integrator::euler, Integrator::rk4})
    for (int agents : {12, 6}) {
      EXPECT_EQ(
          formation_run_allocations(DistanceCoupledFormation::name, noise, true, integrator, 1.0, agents),
          formation_run_allocations(DistanceCoupledFormation::name, noise, true, integrator, 0.5, agents))
          << agents << " agents " << to_string(integrator);
      EXPECT_EQ(formation_run_allocations(GradientFormation::name, noise, true, integrator, 1.0, agents),
                formation_run_allocations(GradientFormation::name, noise, true, integrator, 0.5, agents))
          << "gradient, " << agents << " agents " << to_string(integrator);
    }
}

TEST(FormationNoAllocation, RunsDoAllocateAtSetUp) {
  SKIP_WITHOUT_COUNTER();  // the N-vs-2N comparisons above are not vacuous
  EXPECT_GT(formation_run_allocations(DistanceCoupledFormation::name, NoiseModel::uniform(0.1), false,
                                      Integrator::euler, 0.1),
            0);
}

// Every agent model's step loop (ranging points, model derivative, limits, state columns)
// allocates nothing either.
TEST(FormationNoAllocation, SimulatorStepLoopEveryAgentModel) {
  SKIP_WITHOUT_COUNTER();
  const std::vector<AgentModel> models{SingleIntegratorBody{0.5},
                                       DoubleIntegratorBody{3.0 * Eigen::MatrixXd::Identity(2, 2), 0.5},
                                       UnicycleBody{0.2, 1.0, 2.0}};
  for (const AgentModel& model : models) {
    for (const std::string_view law : dcoupling::testing::kBothLaws) {
      for (bool noisy : {false, true}) {
        for (Integrator integrator : {Integrator::euler, Integrator::rk4}) {
          FormationScenario s;
          s.formation = ring(2, 16);
          s.law = dcoupling::testing::law_named(law, -5.0 * Eigen::MatrixXd::Identity(2, 2), 0.001);
          s.start.perturbation = 1.0;
          s.model = model;
          s.start.headings = Eigen::VectorXd::LinSpaced(16, -3.0, 3.0);
          if (noisy) s.noise = NoiseModel::uniform(0.1);
          SimulationOptions o;
          o.integrator = integrator;
          o.duration = 0.5;
          o.converged_below = 0.0;
          AllocationProbe probe(100);
          simulate_formation(prepare_formation(s), formation_start(s, 1), o, 1, &probe);
          ASSERT_EQ(probe.counts.size(), 51u);
          for (std::size_t i = 1; i + 1 < probe.counts.size(); ++i)
            ASSERT_EQ(probe.counts[i] - probe.counts[i - 1], 0)
                << "step " << i << " " << model.name() << " " << law << (noisy ? " noisy " : " exact ")
                << to_string(integrator);
        }
      }
    }
  }
}

// Sampled-data control: the held commands and the delay ring are sized before the loop.
TEST(FormationNoAllocation, SampledStepLoopEveryAgentModelBothLaws) {
  SKIP_WITHOUT_COUNTER();
  const std::vector<AgentModel> models{SingleIntegratorBody{},
                                       DoubleIntegratorBody{.damping = 3.0 * Eigen::MatrixXd::Identity(2, 2)},
                                       UnicycleBody{.offset = 0.2}};
  for (const AgentModel& model : models)
    for (const std::string_view law : dcoupling::testing::kBothLaws)
      for (bool noisy : {false, true}) {
        FormationScenario s;
        s.formation = ring(2, 16);
        s.law = dcoupling::testing::law_named(law, -5.0 * Eigen::MatrixXd::Identity(2, 2), 0.001);
        s.start.perturbation = 1.0;
        s.model = model;
        s.control = {0.03, 2};
        if (noisy) s.noise = NoiseModel::uniform(0.1);
        SimulationOptions o;
        o.integrator = Integrator::rk4;
        o.duration = 0.5;
        o.converged_below = 0.0;
        AllocationProbe probe(100);
        simulate_formation(prepare_formation(s), formation_start(s, 1), o, 1, &probe);
        ASSERT_EQ(probe.counts.size(), 51u);
        for (std::size_t i = 1; i + 1 < probe.counts.size(); ++i)
          ASSERT_EQ(probe.counts[i] - probe.counts[i - 1], 0)
              << "step " << i << " " << model.name() << " " << law << (noisy ? " noisy" : "");
      }
}

// formation_schedule: the switch (law pointers, Kabsch reference, per-shape subset
// estimators built before the loop) allocates nothing; the switch is at step 20 of 50.
TEST(FormationNoAllocation, ScheduleSwitchAllocatesNothing) {
  SKIP_WITHOUT_COUNTER();
  NoiseModel dropouts = NoiseModel::uniform(0.05);
  dropouts.dropout = 0.2;
  for (const std::string_view law : dcoupling::testing::kBothLaws)
    for (const NoiseModel& noise : {NoiseModel::exact(), NoiseModel::uniform(0.1), dropouts})
      for (Integrator integrator : {Integrator::euler, Integrator::rk4}) {
        FormationScenario s;
        Eigen::MatrixXd second = ring(2, 6);
        second.row(0) *= 1.5;
        s.schedule = {{0.0, ring(2, 6)}, {0.2, second}};
        s.formation = second;
        s.law = dcoupling::testing::law_named(law, -5.0 * Eigen::MatrixXd::Identity(2, 2), 0.001);
        s.start.perturbation = 1.0;
        s.noise = noise;
        SimulationOptions o;
        o.integrator = integrator;
        o.dt = 0.01;
        o.duration = 0.5;
        o.converged_below = 0.0;
        AllocationProbe probe(100);
        const FormationResult r =
            simulate_formation(prepare_formation(s), formation_start(s, 1), o, 1, &probe);
        ASSERT_EQ(r.shape, 1);
        ASSERT_EQ(probe.counts.size(), 51u);
        for (std::size_t i = 1; i + 1 < probe.counts.size(); ++i)
          ASSERT_EQ(probe.counts[i] - probe.counts[i - 1], 0)
              << "step " << i << " " << law << " " << noise.name() << " " << to_string(integrator);
      }
}

// A law and a body defined outside the library (tests/extension) through the same loop: its
// step allocates nothing either (noise with dropouts: the subset estimators built per call).
namespace {

long extension_run_allocations(double duration) {
  NoiseModel noise = NoiseModel::gaussian(0.02);
  noise.dropout = 0.2;
  BasicFormationProblem<toy::ProportionalEstimateLaw, toy::CarBody> problem{
      toy::ProportionalEstimateLaw(ring(2, 8), 0.5), noise, toy::CarBody(0.2, 0.5)};
  return whole_run_allocations(problem, ring(2, 8) * 1.1, Integrator::euler, duration);
}

}  // namespace

TEST(FormationNoAllocation, ALawAndABodyFromOutsideTheLibraryAllocateNothingPerStep) {
  SKIP_WITHOUT_COUNTER();
  EXPECT_EQ(extension_run_allocations(1.0), extension_run_allocations(0.5));
}
