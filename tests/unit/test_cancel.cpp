// SimulationOptions::cancel: a host (the Python bindings' Ctrl-C) stops a run between steps.
// A flag set before the run stops it at step 0; one set by the observer mid-run stops it
// on the next step, with the state reached so far and status max_time.
#include <gtest/gtest.h>

#include <atomic>

#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/homing_scenario.hpp"

using namespace dcoupling;

namespace {

FormationScenario square_formation() {
  FormationScenario s;
  s.formation = (Eigen::MatrixXd(2, 4) << 0, 10, 10, 0, 0, 0, 10, 10).finished();
  s.law = DistanceCoupledParameters{-Eigen::MatrixXd::Identity(2, 2)};
  s.start.perturbation = 2.0;
  return s;
}

SimulationOptions long_run(const std::atomic<bool>* cancel) {
  SimulationOptions o;
  o.duration = 1e4;  // 1e6 steps unless stopped
  o.converged_below = 0.0;
  o.cancel = cancel;
  return o;
}

// Sets the flag when the observer has seen `after` samples.
struct CancelAfter : FormationObserver, HomingObserver {
  CancelAfter(std::atomic<bool>& flag, int after) : flag_(flag), after_(after) {}
  void on_sample(double, const Eigen::MatrixXd&, const Eigen::MatrixXd*, double) override { count(); }
  void on_sample(double, int, const Eigen::VectorXd&, const Eigen::VectorXd&, double) override { count(); }
  void count() {
    if (++samples == after_) flag_ = true;
  }
  std::atomic<bool>& flag_;
  int after_;
  int samples = 0;
};

}  // namespace

TEST(Cancel, FormationStopsOnTheStepAfterTheFlag) {
  const FormationScenario s = square_formation();
  const FormationProblem problem = prepare_formation(s);
  const Eigen::MatrixXd start = formation_start(s, 1);
  std::atomic<bool> flag{false};
  CancelAfter observer(flag, 5);
  const FormationResult r = simulate_formation(problem, start, long_run(&flag), 1, &observer);
  EXPECT_EQ(r.status, RunStatus::max_time);
  EXPECT_EQ(r.steps, 5);  // samples at steps 0..4, then the flag is seen before step 5
  EXPECT_DOUBLE_EQ(r.time, 5 * 0.01);
  // The same five steps as an uncancelled run of exactly five steps.
  SimulationOptions five = long_run(nullptr);
  five.duration = 0.05;
  const FormationResult reference = simulate_formation(problem, start, five, 1);
  EXPECT_EQ(r.final_positions, reference.final_positions);
}

TEST(Cancel, FlagSetBeforeTheRunStopsAtStepZero) {
  const FormationScenario s = square_formation();
  std::atomic<bool> flag{true};
  const FormationResult r =
      simulate_formation(prepare_formation(s), formation_start(s, 1), long_run(&flag), 1);
  EXPECT_EQ(r.steps, 0);
  EXPECT_EQ(r.final_positions, formation_start(s, 1));
}

TEST(Cancel, HomingStopsEveryActiveAgent) {
  HomingScenario s;
  s.believed_anchors = (Eigen::MatrixXd(2, 3) << -5, 5, 0, -5, -5, 5).finished();
  s.world_T_anchor = AffineTransform::identity(2);
  s.gain = -Eigen::MatrixXd::Identity(2, 2);
  s.starts = (Eigen::MatrixXd(2, 2) << 3, -6, 4, 2).finished();
  s.targets = Eigen::MatrixXd::Zero(2, 2);
  const PreparedHoming prepared = prepare_homing(s);
  std::atomic<bool> flag{false};
  CancelAfter observer(flag, 2 * 3);  // two agents, three steps
  const HomingResult r = simulate_homing(prepared.problem, prepared.agents, long_run(&flag), 1, &observer);
  EXPECT_EQ(r.status, RunStatus::max_time);
  ASSERT_EQ(r.agents.size(), 2u);
  for (const auto& a : r.agents) {
    EXPECT_EQ(a.status, RunStatus::max_time);
    EXPECT_EQ(a.steps, 3);
  }
}
