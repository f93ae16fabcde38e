// Size contracts of the noexcept entry points (include/dcoupling/core/argument_checks.hpp):
// with the checks active (Debug, sanitizer builds) a wrong size stops the process with a
// message naming the argument instead of writing past a buffer. Skipped where the checks
// are compiled out (NDEBUG), since there the calls below are undefined behaviour.
#include <gtest/gtest.h>

#include "dcoupling/control/formation_controller.hpp"
#include "dcoupling/control/gradient_formation.hpp"
#include "dcoupling/control/homing_controller.hpp"
#include "dcoupling/core/argument_checks.hpp"
#include "dcoupling/estimation/distance_coupled_estimator.hpp"
#include "dcoupling/sim/formation_simulation.hpp"
#include "dcoupling/sim/measurement.hpp"
#include "oracles/matrix_form_estimator.hpp"

using namespace dcoupling;

namespace {

#define SKIP_UNLESS_ARGUMENT_CHECKS()                                                 \
  do {                                                                                \
    if (!::dcoupling::detail::argument_checks_enabled)                                \
      GTEST_SKIP() << "argument size checks are compiled out in this build (NDEBUG)"; \
    GTEST_FLAG_SET(death_test_style, "threadsafe");                                   \
  } while (false)

Eigen::MatrixXd triangle() {
  Eigen::MatrixXd anchors(2, 3);
  anchors << -5, 5, 0, -5, -5, 5;
  return anchors;
}

}  // namespace

TEST(ArgumentChecksDeathTest, EstimatorOutputAndDistances) {
  SKIP_UNLESS_ARGUMENT_CHECKS();
  const DistanceCoupledEstimator estimator(triangle());
  const Eigen::VectorXd d = Eigen::Vector3d(1, 2, 3);
  Eigen::VectorXd unsized, x(2);
  EXPECT_DEATH(estimator.estimate(d, unsized), "position_out.size\\(\\) is 0, expected dimension\\(\\) = 2");
  EXPECT_DEATH(estimator.estimate(Eigen::VectorXd(Eigen::Vector2d(1, 2)), x),
               "distances.size\\(\\) is 2, expected anchor_count\\(\\) = 3");
  estimator.estimate(d, x);  // the right sizes pass
  EXPECT_TRUE(x.allFinite());

  const oracles::MatrixFormEstimator literal(estimator);
  Eigen::VectorXd short_h(2);
  EXPECT_DEATH(literal.estimate(d, short_h, x), "workspace_h.size\\(\\) is 2, expected b_.size\\(\\) = 3");
}

TEST(ArgumentChecksDeathTest, FormationExactEstimateAndCommand) {
  SKIP_UNLESS_ARGUMENT_CHECKS();
  const DistanceCoupledFormation formation(triangle(), -1.0);
  const Eigen::MatrixXd X = triangle();
  FormationWorkspace ws(2, 3), small_ws(2, 2);
  Eigen::MatrixXd unsized, estimates(2, 3), command(2, 3);
  // The 2-D path wrote through a map of an unsized output before the check existed.
  EXPECT_DEATH(formation.estimate_exact(X, ws, unsized), "estimates_out\\)\\.rows\\(\\) is 0");
  EXPECT_DEATH(formation.estimate_exact(X.leftCols(2), ws, estimates), "positions\\)\\.cols\\(\\) is 2");
  EXPECT_DEATH(formation.estimate_exact(X, small_ws, estimates), "ws.centred\\)\\.cols\\(\\) is 2");
  formation.estimate_exact(X, ws, estimates);
  EXPECT_DEATH(formation.command(estimates, unsized), "command_out\\)\\.rows\\(\\) is 0");
  formation.command(estimates, command);
  EXPECT_LT(command.norm(), 1e-9);  // X = X_eq
}

TEST(ArgumentChecksDeathTest, ControllersAndMeasurements) {
  SKIP_UNLESS_ARGUMENT_CHECKS();
  const HomingController homing = HomingController::scalar(-5.0, 2);
  Eigen::VectorXd u3(3), u2(2);
  EXPECT_DEATH(homing.command(Eigen::Vector2d(1, 1), Eigen::Vector2d(0, 0), u3),
               "command_out.size\\(\\) is 3, expected gain.rows\\(\\) = 2");

  const GradientFormation gradient(triangle(), 1.0);
  const Eigen::MatrixXd X = triangle();
  EXPECT_DEATH(gradient.agent_command(X, 0, Eigen::Vector2d(1, 1), u2), "distances.size\\(\\) is 2");
  Eigen::MatrixXd unsized;
  EXPECT_DEATH(gradient.command(X, unsized), "command_out\\)\\.rows\\(\\) is 0");

  Rng rng(1);
  Eigen::VectorXd d2(2);
  EXPECT_DEATH(measure_distances(triangle(), Eigen::Vector2d(0, 0), NoiseModel::exact(), rng, d2),
               "distances_out.size\\(\\) is 2, expected anchors.cols\\(\\) = 3");
  EXPECT_DEATH(measure_agent_distances(X, 0, NoiseModel::exact(), rng, d2),
               "distances_out.size\\(\\) is 2, expected positions.cols\\(\\) = 3");

  const DistanceCoupledFormation formation(triangle(), -1.0);
  FormationWorkspace ws(2, 3);
  Rng rngs[3] = {Rng(1), Rng(2), Rng(3)};
  EXPECT_DEATH(measured_formation_estimates(formation.formation_estimator(), X, NoiseModel::exact(), rngs, ws,
                                            unsized),
               "estimates_out\\)\\.rows\\(\\) is 0");
}
