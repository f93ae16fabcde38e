// The barrier filter's step (grid build, k nearest, rows, the active-set QP) on buffers
// sized once: no malloc in the loop (the counter of allocation_counter.hpp, as the formation test).
#include <gtest/gtest.h>

#include <cmath>

#include "allocation_counter.hpp"
#include "dcoupling/control/barrier_filter.hpp"
#include "dcoupling/sim/homing_scenario.hpp"

using namespace dcoupling;

TEST(BarrierNoAllocation, FilterStepAllocatesNothing) {
  if (!dcoupling::testing::allocation_counting())
    GTEST_SKIP() << "malloc cannot be counted in this build (sanitizer or not glibc)";
  for (int n : {2, 3}) {
    const int m = 64;
    BarrierFilterOptions o;
    o.radius = 0.2;
    o.gamma = 10.0;
    o.neighbours = 8;
    o.lower = Eigen::VectorXd::Constant(n, -6.0);
    o.upper = Eigen::VectorXd::Constant(n, 6.0);
    BarrierWorkspace ws(n, m, o);
    Eigen::MatrixXd X(n, m), U(n, m);
    for (int k = 0; k < m; ++k) {
      const double a = 6.283185307179586 * k / m;
      X.col(k).setZero();
      X(0, k) = 5 * std::cos(a);
      X(1, k) = 5 * std::sin(a);
    }
    auto relative = [](Eigen::Index, Eigen::Index, Eigen::VectorXd& e) { e *= 1.001; };
    auto hold = [](Eigen::Index, auto&& column) { column.setZero(); };
    const auto before = dcoupling::testing::allocation_count();
    int constrained = 0;
    for (int step = 0; step < 50; ++step) {
      U = -X;  // everyone to the centre: the rows bind
      constrained += filter_commands(o, ws, X, X, nullptr, relative, hold, U).constrained;
      X += 0.05 * U;
    }
    EXPECT_EQ(dcoupling::testing::allocation_count() - before, 0u) << "n = " << n;
    EXPECT_GT(constrained, 0);
  }
}

namespace {
// A homing swap with `safety:` (every body), run for `duration`: what it allocates in total.
std::size_t safe_homing_allocations(double duration, const dcoupling::AgentModel& body) {
  using namespace dcoupling;
  HomingScenario s;
  s.believed_anchors.resize(2, 4);
  s.believed_anchors << -6, 6, 6, -6, -6, -6, 6, 6;
  s.world_T_anchor = {Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero()};
  s.gain = -Eigen::MatrixXd::Identity(2, 2);
  s.starts.resize(2, 6);
  for (int k = 0; k < 6; ++k) s.starts.col(k) << 2.5 * std::cos(k * 1.047), 2.5 * std::sin(k * 1.047);
  s.targets = -s.starts;
  s.noise = NoiseModel::uniform(0.01);
  s.noise.dropout = 0.1;
  s.model = body;
  SafetySettings safety;
  safety.filter.radius = 0.2;
  safety.filter.lower = Eigen::Vector2d(-4, -4);
  safety.filter.upper = Eigen::Vector2d(4, 4);
  safety.sidestep = true;
  s.safety = safety;
  const PreparedHoming prepared = prepare_homing(s);
  SimulationOptions o;
  o.dt = 0.02;
  o.duration = duration;
  o.converged_below = 0.0;
  const std::size_t before = dcoupling::testing::allocation_count();
  simulate_homing(prepared.problem, prepared.agents, o, 3);
  return dcoupling::testing::allocation_count() - before;
}
}  // namespace

TEST(BarrierNoAllocation, HomingStepWithSafetyAllocatesNothing) {
  if (!dcoupling::testing::allocation_counting())
    GTEST_SKIP() << "malloc cannot be counted in this build (sanitizer or not glibc)";
  using namespace dcoupling;
  for (const AgentModel& body : {AgentModel{SingleIntegratorBody{1.0}}, AgentModel{UnicycleBody{0.1, 1.0}},
                                 AgentModel{DoubleIntegratorBody{Eigen::MatrixXd::Identity(2, 2), 1.0}}})
    EXPECT_EQ(safe_homing_allocations(2.0, body), safe_homing_allocations(4.0, body));
}
