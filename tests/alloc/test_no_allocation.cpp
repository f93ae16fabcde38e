// No heap allocation inside a step loop: a run of 2N steps allocates exactly as often as a
// run of N steps (set-up allocations are the same; the loop adds none).
#include <gtest/gtest.h>

#include <cstddef>
#include <new>

#include "allocation_counter.hpp"
#include "dcoupling/estimation/distance_coupled_estimator.hpp"
#include "dcoupling/sim/homing_scenario.hpp"

using namespace dcoupling;
using dcoupling::testing::allocation_count;

namespace {

std::size_t homing_allocations(double duration, Integrator integrator, NoiseModel noise,
                               const AgentModel& model = {}, bool waypoints = false) {
  HomingScenario s;
  s.believed_anchors.resize(2, 4);
  s.believed_anchors << -5, 5, 0, 1, -5, -5, 5, 2;
  s.world_T_anchor = {rotation_2d(30), Eigen::Vector2d(1, -1)};
  s.gain = -Eigen::MatrixXd::Identity(2, 2);
  s.starts.resize(2, 3);
  s.starts << 3, -4, 8, 4, 1, -2;
  s.targets = Eigen::MatrixXd::Zero(2, 3);
  s.noise = noise;
  s.model = model;
  // Waypoints: every switch happens within the first second (so inside both runs compared).
  if (waypoints)
    s.waypoints = {{{0.0, Eigen::Vector2d(0, 0), {}}, {0.3, Eigen::Vector2d(1, 2), {}}},
                   {},
                   {{0.0, Eigen::Vector2d(1, 0), {}},
                    {0.25, Eigen::Vector2d(-1, 0), {}},
                    {0.6, Eigen::Vector2d(2, 2), {}}}};
  const PreparedHoming prepared = prepare_homing(s);
  SimulationOptions o;
  o.integrator = integrator;
  o.dt = 0.01;
  o.duration = duration;
  o.converged_below = 0.0;
  const std::size_t before = allocation_count();
  const auto result = simulate_homing(prepared.problem, prepared.agents, o, 3);
  const std::size_t used = allocation_count() - before;
  EXPECT_EQ(result.steps, static_cast<std::int64_t>(duration / 0.01 + 0.5));
  return used;
}

}  // namespace

// The allocations must escape so the compiler cannot elide them.
std::vector<double>* volatile g_escape = nullptr;

TEST(NoAllocation, CounterSeesOperatorNewAndEigenBuffers) {
  if (!dcoupling::testing::allocation_counting()) GTEST_SKIP() << "malloc cannot be counted in this build";
  const std::size_t before = allocation_count();
  g_escape = new std::vector<double>(100);
  delete g_escape;
  EXPECT_GE(allocation_count() - before, 2u);
  const std::size_t before_eigen = allocation_count();
  Eigen::MatrixXd m = Eigen::MatrixXd::Random(20, 20);
  Eigen::MatrixXd product = m * m;
  EXPECT_GT(product.norm(), 0.0);
  EXPECT_GE(allocation_count() - before_eigen, 2u);
}

// Called through volatile pointers, so the optimiser can neither see nor elide the pair
// (GCC removes a `new`/`delete` pair whose result does not escape).
void* (*volatile g_operator_new)(std::size_t) = ::operator new;
void (*volatile g_operator_delete)(void*) noexcept = ::operator delete;
void* volatile g_raw_escape = nullptr;

TEST(NoAllocation, CounterSeesRawOperatorNew) {
  if (!dcoupling::testing::allocation_counting()) GTEST_SKIP() << "malloc cannot be counted in this build";
  const std::size_t before = allocation_count();
  g_raw_escape = g_operator_new(100 * sizeof(double));
  g_operator_delete(g_raw_escape);
  g_raw_escape = g_operator_new(8);
  g_operator_delete(g_raw_escape);
  EXPECT_GE(allocation_count() - before, 2u);
}

TEST(NoAllocation, EstimatorEstimateDoesNotAllocate) {
  if (!dcoupling::testing::allocation_counting()) GTEST_SKIP() << "malloc cannot be counted in this build";
  Eigen::MatrixXd anchors(3, 8);
  anchors.setRandom();
  const DistanceCoupledEstimator estimator(anchors);
  const Eigen::VectorXd d = Eigen::VectorXd::Constant(8, 2.0);
  Eigen::Vector3d x;
  const std::size_t before = allocation_count();
  for (int i = 0; i < 1000; ++i) estimator.estimate(d, x);
  EXPECT_EQ(allocation_count() - before, 0u);
}

TEST(NoAllocation, HomingStepLoop) {
  if (!dcoupling::testing::allocation_counting()) GTEST_SKIP() << "malloc cannot be counted in this build";
  for (Integrator integrator : {Integrator::euler, Integrator::rk4})
    for (NoiseModel noise : {NoiseModel::exact(), NoiseModel::uniform(0.5), NoiseModel::gaussian(0.2)})
      EXPECT_EQ(homing_allocations(2.0, integrator, noise), homing_allocations(1.0, integrator, noise))
          << to_string(integrator) << " " << noise.name();
}

// Dropouts (the tabulated subset estimates, the hold) and outliers allocate nothing per step.
TEST(NoAllocation, HomingStepLoopWithRangeFaults) {
  if (!dcoupling::testing::allocation_counting()) GTEST_SKIP() << "malloc cannot be counted in this build";
  NoiseModel noise = NoiseModel::gaussian(0.1);
  noise.dropout = 0.4;
  noise.outlier_probability = 0.1;
  noise.outlier_low = 0.5;
  noise.outlier_high = 3.0;
  for (Integrator integrator : {Integrator::euler, Integrator::rk4})
    EXPECT_EQ(homing_allocations(2.0, integrator, noise), homing_allocations(1.0, integrator, noise))
        << to_string(integrator);
}

TEST(NoAllocation, HomingStepLoopEveryAgentModel) {
  if (!dcoupling::testing::allocation_counting()) GTEST_SKIP() << "malloc cannot be counted in this build";
  const std::vector<AgentModel> models{SingleIntegratorBody{0.5},
                                       DoubleIntegratorBody{3.0 * Eigen::MatrixXd::Identity(2, 2), 0.5},
                                       UnicycleBody{0.2, 1.0, 2.0}};
  for (const AgentModel& model : models)
    for (Integrator integrator : {Integrator::euler, Integrator::rk4})
      for (NoiseModel noise : {NoiseModel::exact(), NoiseModel::uniform(0.1)})
        EXPECT_EQ(homing_allocations(2.0, integrator, noise, model),
                  homing_allocations(1.0, integrator, noise, model))
            << model.name() << " " << to_string(integrator) << " " << noise.name();
}

namespace {

// The homing run above with sampled-data control (control.period, control.delay).
std::size_t sampled_homing_allocations(double duration, Integrator integrator, const AgentModel& model,
                                       SampledControl control) {
  HomingScenario s;
  s.believed_anchors.resize(2, 4);
  s.believed_anchors << -5, 5, 0, 1, -5, -5, 5, 2;
  s.world_T_anchor = {rotation_2d(30), Eigen::Vector2d(1, -1)};
  s.gain = -Eigen::MatrixXd::Identity(2, 2);
  s.starts.resize(2, 3);
  s.starts << 3, -4, 8, 4, 1, -2;
  s.targets = Eigen::MatrixXd::Zero(2, 3);
  s.noise = NoiseModel::uniform(0.1);
  s.model = model;
  s.control = control;
  const PreparedHoming prepared = prepare_homing(s);
  SimulationOptions o;
  o.integrator = integrator;
  o.dt = 0.01;
  o.duration = duration;
  o.converged_below = 0.0;
  const std::size_t before = allocation_count();
  const auto result = simulate_homing(prepared.problem, prepared.agents, o, 3);
  const std::size_t used = allocation_count() - before;
  EXPECT_EQ(result.steps, static_cast<std::int64_t>(duration / 0.01 + 0.5));
  return used;
}

}  // namespace

// The sample-and-hold and the delay ring are sized before the loop: nothing per step.
TEST(NoAllocation, SampledHomingStepLoopEveryAgentModel) {
  if (!dcoupling::testing::allocation_counting()) GTEST_SKIP() << "malloc cannot be counted in this build";
  const std::vector<AgentModel> models{SingleIntegratorBody{},
                                       DoubleIntegratorBody{.damping = 3.0 * Eigen::MatrixXd::Identity(2, 2)},
                                       UnicycleBody{.offset = 0.2}};
  for (const AgentModel& model : models)
    for (Integrator integrator : {Integrator::euler, Integrator::rk4})
      for (const SampledControl control : {SampledControl{0.01, 0}, SampledControl{0.05, 3}})
        EXPECT_EQ(sampled_homing_allocations(2.0, integrator, model, control),
                  sampled_homing_allocations(1.0, integrator, model, control))
            << model.name() << " " << to_string(integrator) << " delay " << control.delay;
}

// agents[].waypoints: a switch is an index bump, no allocation (N steps vs 2N steps).
TEST(NoAllocation, HomingWaypointSwitchesAllocateNothing) {
  if (!dcoupling::testing::allocation_counting()) GTEST_SKIP() << "malloc cannot be counted in this build";
  NoiseModel faults = NoiseModel::gaussian(0.1);
  faults.dropout = 0.3;
  for (Integrator integrator : {Integrator::euler, Integrator::rk4})
    for (NoiseModel noise : {NoiseModel::exact(), faults})
      EXPECT_EQ(homing_allocations(2.0, integrator, noise, {}, true),
                homing_allocations(1.0, integrator, noise, {}, true))
          << to_string(integrator) << " " << noise.name();
}
