// Symmetries the results must respect: anchor order does not matter (exact distances), and
// permuting agents permutes their results.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>

#include "dcoupling/sim/homing_scenario.hpp"
#include "eigen_testing.hpp"

using namespace dcoupling;
using dcoupling::testing::random_matrix;

TEST(Determinism, AnchorOrderDoesNotChangeTheEstimateOrTheTrajectory) {
  for (int trial = 0; trial < 20; ++trial) {
    Rng rng(77, {static_cast<std::uint64_t>(trial)});
    const int n = 2 + trial % 2, p = n + 1 + trial % 5;
    HomingScenario s;
    s.believed_anchors = random_matrix(rng, n, p, 6.0);
    s.world_T_anchor = {dcoupling::testing::random_rotation(rng, n), random_matrix(rng, n, 1, 1.0)};
    s.gain = -2 * Eigen::MatrixXd::Identity(n, n);
    s.starts = random_matrix(rng, n, 2, 5.0);
    s.targets = random_matrix(rng, n, 2, 1.0);
    std::vector<int> order(static_cast<std::size_t>(p));
    std::iota(order.begin(), order.end(), 0);
    std::reverse(order.begin(), order.end());
    std::rotate(order.begin(), order.begin() + 1, order.end());
    HomingScenario permuted = s;
    for (int i = 0; i < p; ++i)
      permuted.believed_anchors.col(i) = s.believed_anchors.col(order[static_cast<std::size_t>(i)]);
    const auto a = prepare_homing(s), b = prepare_homing(permuted);
    const Eigen::VectorXd x = random_matrix(rng, n, 1, 4.0);
    EXPECT_EIGEN_NEAR(
        a.problem.estimator.estimate(dcoupling::testing::exact_distances(a.problem.true_anchors, x)),
        b.problem.estimator.estimate(dcoupling::testing::exact_distances(b.problem.true_anchors, x)), 1e-10);
    SimulationOptions o;
    o.duration = 2;
    o.converged_below = 0;
    const auto ra = simulate_homing(a.problem, a.agents, o, 1),
               rb = simulate_homing(b.problem, b.agents, o, 1);
    for (std::size_t k = 0; k < ra.agents.size(); ++k)
      EXPECT_EIGEN_NEAR(ra.agents[k].final_position, rb.agents[k].final_position, 1e-9) << "trial " << trial;
  }
}

TEST(Determinism, PermutingAgentsPermutesResults) {
  HomingScenario s;
  s.believed_anchors.resize(2, 3);
  s.believed_anchors << -5, 5, 0, -5, -5, 5;
  s.world_T_anchor = {rotation_2d(20), Eigen::Vector2d(0.5, 0.5)};
  s.gain = -3 * Eigen::MatrixXd::Identity(2, 2);
  s.starts.resize(2, 4);
  s.starts << 1, -4, 7, 2, 3, 3, -1, -6;
  s.targets.resize(2, 4);
  s.targets << 0, 1, -1, 2, 0, 1, 1, -2;
  HomingScenario swapped = s;
  const std::vector<int> order{2, 0, 3, 1};
  for (int k = 0; k < 4; ++k) {
    swapped.starts.col(k) = s.starts.col(order[k]);
    swapped.targets.col(k) = s.targets.col(order[k]);
  }
  const auto a = prepare_homing(s), b = prepare_homing(swapped);
  SimulationOptions o;
  o.duration = 3;
  o.converged_below = 1e-8;
  const auto ra = simulate_homing(a.problem, a.agents, o, 5), rb = simulate_homing(b.problem, b.agents, o, 5);
  for (int k = 0; k < 4; ++k) {
    EXPECT_EIGEN_NEAR(rb.agents[k].final_position, ra.agents[order[k]].final_position, 0.0);
    EXPECT_EQ(rb.agents[k].steps, ra.agents[order[k]].steps);
  }
}
