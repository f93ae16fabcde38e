// Time-varying targets: homing waypoints and formation_schedule against literal loops written
// here (single integrator, explicit Euler, exact ranges, the estimate x = (A^T A)^{-1} A^T (h - b)
// of eq:distance-coupled_position built from the anchors / the shape in force), across the
// switches; V and W measured to the target in force; convergence only once the last target is in force.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <vector>

#include "dcoupling/geometry/kabsch.hpp"
#include "dcoupling/geometry/transform.hpp"
#include "dcoupling/scenario/detail/summary_json.hpp"
#include "dcoupling/scenario/homing_output.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/homing_scenario.hpp"
#include "dcoupling/sim/schedule.hpp"
#include "eigen_testing.hpp"
#include "formation_law_fixtures.hpp"

using namespace dcoupling;

namespace {

// eq:distance-coupled_position over all pairs i < j, literally: A, b from the anchors, h from
// the squared ranges, then the least-squares solve.
Eigen::VectorXd literal_estimate(const Eigen::MatrixXd& anchors, const Eigen::VectorXd& ranges) {
  const Eigen::Index n = anchors.rows(), p = anchors.cols();
  const Eigen::Index rows = p * (p - 1) / 2;
  Eigen::MatrixXd A(rows, n);
  Eigen::VectorXd b(rows), h(rows);
  Eigen::Index r = 0;
  for (Eigen::Index i = 0; i < p; ++i)
    for (Eigen::Index j = i + 1; j < p; ++j, ++r) {
      A.row(r) = -2.0 * (anchors.col(i) - anchors.col(j)).transpose();
      b[r] = anchors.col(i).squaredNorm() - anchors.col(j).squaredNorm();
      h[r] = ranges[i] * ranges[i] - ranges[j] * ranges[j];
    }
  return (A.transpose() * A).ldlt().solve(A.transpose() * (h - b));
}

struct HomingSampleRow {
  double t;
  Eigen::VectorXd position;
  double V;
};

class HomingRows : public HomingObserver {
 public:
  void on_sample(double t, int agent, const Eigen::VectorXd& position, const Eigen::VectorXd&,
                 double V) override {
    if (agent == 0) rows.push_back({t, position, V});
  }
  std::vector<HomingSampleRow> rows;
};

HomingScenario waypoint_scenario() {
  HomingScenario s;
  s.believed_anchors = (Eigen::MatrixXd(2, 3) << -5, 5, 0, -5, -5, 5).finished();
  s.world_T_anchor = AffineTransform::identity(2);
  s.world_T_anchor.linear = rotation_2d(20.0);
  s.world_T_anchor.translation = Eigen::Vector2d(0.5, -0.3);
  s.gain = -5.0 * Eigen::MatrixXd::Identity(2, 2);
  s.pairs = PairSet::all_pairs();
  s.starts = Eigen::Vector2d(3, 4);
  s.noise = NoiseModel::exact();
  s.waypoints = {{{0.0, Eigen::Vector2d(0, 0), {}},
                  {0.5, Eigen::Vector2d(2, 1), {}},
                  {1.0, Eigen::Vector2d(-1, 2), {}}}};
  s.targets = Eigen::Vector2d(-1, 2);
  return s;
}

}  // namespace

TEST(Schedule, SwitchStepIsTheFirstStepAtOrAfterTheTime) {
  EXPECT_EQ(switch_step(0.0, 0.01), 0);
  EXPECT_EQ(switch_step(0.5, 0.01), 50);  // 0.5 / 0.01 = 50.000000000000007
  EXPECT_EQ(switch_step(0.7, 0.1), 7);    // 0.7 / 0.1 = 6.999999999999999
  EXPECT_EQ(switch_step(0.505, 0.01), 51);
}

// The simulator's homing trajectory equals the literal Euler loop across two switches, and V
// is measured to the equilibrium R x_eq + r of the waypoint in force.
TEST(Schedule, HomingWaypointsMatchALiteralLoopAcrossTheSwitches) {
  const HomingScenario s = waypoint_scenario();
  const PreparedHoming prepared = prepare_homing(s);
  SimulationOptions o;
  o.dt = 0.01;
  o.duration = 1.5;
  o.converged_below = 0.0;
  HomingRows rows;
  const HomingResult result = simulate_homing(prepared.problem, prepared.agents, o, 7, &rows);
  ASSERT_EQ(rows.rows.size(), 151u);
  EXPECT_EQ(result.agents[0].waypoint, 2);

  const Eigen::MatrixXd R = s.world_T_anchor.linear;
  const Eigen::VectorXd r = s.world_T_anchor.translation;
  const Eigen::MatrixXd true_anchors = (R * s.believed_anchors).colwise() + r;
  Eigen::VectorXd x = s.starts.col(0);
  for (int step = 0; step <= 150; ++step) {
    const Eigen::VectorXd target = step >= 100  ? s.waypoints[0][2].target
                                   : step >= 50 ? s.waypoints[0][1].target
                                                : s.waypoints[0][0].target;
    const Eigen::VectorXd equilibrium = R * target + r;  // orthogonal T: R x_eq + r
    const auto& row = rows.rows[static_cast<std::size_t>(step)];
    ASSERT_NEAR(row.t, step * 0.01, 1e-12);
    ASSERT_EIGEN_NEAR(row.position, x, 1e-12) << "step " << step;
    ASSERT_NEAR(row.V, (x - equilibrium).squaredNorm(), 1e-10) << "step " << step;
    Eigen::VectorXd ranges(3);
    for (int i = 0; i < 3; ++i) ranges[i] = (x - true_anchors.col(i)).norm();
    x += o.dt * (s.gain * (literal_estimate(s.believed_anchors, ranges) - target));
  }
  EXPECT_NEAR(result.agents[0].final_V,
              (result.agents[0].final_position - (R * s.targets.col(0) + r)).squaredNorm(), 1e-15);
  EXPECT_EIGEN_NEAR(prepared.agents[0].equilibrium, R * s.targets.col(0) + r, 1e-12);
  EXPECT_EIGEN_NEAR(prepared.agents[0].waypoints[1].equilibrium, R * s.waypoints[0][1].target + r, 1e-12);
}

// An agent that starts on waypoint 0's equilibrium is not done: it converges on the last one.
TEST(Schedule, HomingConvergesOnlyOnceTheLastWaypointIsInForce) {
  HomingScenario s = waypoint_scenario();
  s.world_T_anchor = AffineTransform::identity(2);
  s.starts = Eigen::Vector2d(0, 0);
  const PreparedHoming prepared = prepare_homing(s);
  SimulationOptions o;
  o.dt = 0.01;
  o.duration = 20.0;
  o.converged_below = 1e-12;
  HomingRows rows;
  const HomingResult result = simulate_homing(prepared.problem, prepared.agents, o, 1, &rows);
  EXPECT_EQ(result.agents[0].status, RunStatus::converged);
  EXPECT_GT(result.agents[0].steps, 100);
  EXPECT_EQ(result.agents[0].waypoint, 2);
  EXPECT_EIGEN_NEAR(result.agents[0].final_position, Eigen::Vector2d(-1, 2), 1e-5);
  EXPECT_NEAR(rows.rows[50].V, 5.0, 1e-9);  // at the switch to [2, 1], from rest on [0, 0]
  // The summary lists the waypoints and the one in force at the end.
  scenario::Scenario scenario;
  scenario.set_task(s);
  const auto summary = scenario::homing_summary(scenario, prepared, result);
  EXPECT_EQ(summary["agents"][0]["in_force"]["waypoint"], 2);
  EXPECT_EQ(summary["agents"][0]["waypoints"].size(), 3u);
}

TEST(Schedule, HomingRejectsWaypointsOutOfOrder) {
  const HomingScenario s = waypoint_scenario();
  PreparedHoming prepared = prepare_homing(s);
  SimulationOptions o;
  prepared.agents[0].waypoints[2].t = 0.5;
  EXPECT_THROW(simulate_homing(prepared.problem, prepared.agents, o, 1), std::invalid_argument);
  prepared.agents[0].waypoints[2].t = 1.0;
  prepared.agents[0].waypoints[0].t = 0.1;
  EXPECT_THROW(simulate_homing(prepared.problem, prepared.agents, o, 1), std::invalid_argument);
}

namespace {

struct FormationRow {
  double t;
  Eigen::MatrixXd positions;
  double W;
};

class FormationRows : public FormationObserver {
 public:
  void on_sample(double t, const Eigen::MatrixXd& positions, const Eigen::MatrixXd*, double W) override {
    rows.push_back({t, positions, W});
  }
  std::vector<FormationRow> rows;
};

Eigen::MatrixXd square_shape() { return (Eigen::MatrixXd(2, 4) << 0, 10, 10, 0, 0, 0, 10, 10).finished(); }
Eigen::MatrixXd triangle_shape() { return (Eigen::MatrixXd(2, 4) << 0, 12, 6, 6, 0, 0, 10, 3.5).finished(); }

FormationScenario schedule_scenario(std::string_view law) {
  FormationScenario s;
  s.schedule = {{0.0, square_shape()}, {2.0, triangle_shape()}};
  s.formation = triangle_shape();
  s.law = dcoupling::testing::law_named(law, -5.0 * Eigen::MatrixXd::Identity(2, 2), 0.02);
  s.start.positions =
      square_shape() + (Eigen::MatrixXd(2, 4) << 1, -0.5, 0.3, 0.8, -0.7, 0.2, 1.1, -0.4).finished();
  s.start.positions.colwise() += Eigen::Vector2d(3, -2);
  s.noise = NoiseModel::exact();
  return s;
}

// eq:formation_control per agent, literally: agent k's ranges to every agent (its own 0),
// the estimate from the shape in force as anchors, u_k = C (x̃_k - x_eq,k).
Eigen::MatrixXd literal_distance_coupled(const Eigen::MatrixXd& X, const Eigen::MatrixXd& shape,
                                         const Eigen::MatrixXd& C) {
  Eigen::MatrixXd U(X.rows(), X.cols());
  for (Eigen::Index k = 0; k < X.cols(); ++k) {
    Eigen::VectorXd ranges(X.cols());
    for (Eigen::Index i = 0; i < X.cols(); ++i) ranges[i] = (X.col(k) - X.col(i)).norm();
    U.col(k) = C * (literal_estimate(shape, ranges) - shape.col(k));
  }
  return U;
}

// The gradient law on the complete graph: u_i = -k sum_j (|x_i - x_j|^2 - d*_ij^2)(x_i - x_j).
Eigen::MatrixXd literal_gradient(const Eigen::MatrixXd& X, const Eigen::MatrixXd& shape, double k) {
  Eigen::MatrixXd U = Eigen::MatrixXd::Zero(X.rows(), X.cols());
  for (Eigen::Index i = 0; i < X.cols(); ++i)
    for (Eigen::Index j = 0; j < X.cols(); ++j) {
      if (i == j) continue;
      const double e = (X.col(i) - X.col(j)).squaredNorm() - (shape.col(i) - shape.col(j)).squaredNorm();
      U.col(i) -= k * e * (X.col(i) - X.col(j));
    }
  return U;
}

}  // namespace

// Both laws: the trajectory equals the literal loop across the switch (at t = 2), W is to the
// shape in force (it jumps there) and ends near 0 on the second shape.
TEST(Schedule, FormationScheduleMatchesALiteralLoopAcrossTheSwitch) {
  for (const std::string_view law : dcoupling::testing::kBothLaws) {
    SCOPED_TRACE(std::string(law));
    const FormationScenario s = schedule_scenario(law);
    const FormationProblem problem = prepare_formation(s);
    ASSERT_EQ(problem.schedule.size(), 2u);
    SimulationOptions o;
    o.dt = 0.01;
    o.duration = 6.0;
    o.converged_below = 0.0;
    FormationRows rows;
    const FormationResult result = simulate_formation(problem, formation_start(s, 1), o, 1, &rows);
    ASSERT_EQ(rows.rows.size(), 601u);
    EXPECT_EQ(result.shape, 1);
    Eigen::MatrixXd X = s.start.positions;
    for (int step = 0; step <= 600; ++step) {
      const Eigen::MatrixXd& shape = step >= 200 ? triangle_shape() : square_shape();
      const auto& row = rows.rows[static_cast<std::size_t>(step)];
      ASSERT_EIGEN_NEAR(row.positions, X, 1e-12) << "step " << step;
      ASSERT_NEAR(row.W, formation_error(X, shape), 1e-9) << "step " << step;
      X += o.dt * (law == DistanceCoupledFormation::name
                       ? literal_distance_coupled(X, shape, -5.0 * Eigen::MatrixXd::Identity(2, 2))
                       : literal_gradient(X, shape, 0.02));
    }
    const double before = rows.rows[199].W, at = rows.rows[200].W;
    EXPECT_LT(before, 0.1);
    EXPECT_GT(at, 1.0);
    EXPECT_LT(result.final_W, 1e-3 * at);
    EXPECT_NEAR(result.final_W, formation_error(result.final_positions, triangle_shape()), 1e-12);
  }
}

TEST(Schedule, FormationConvergesOnlyOnceTheLastShapeIsInForce) {
  FormationScenario s = schedule_scenario(DistanceCoupledFormation::name);
  s.start.positions = square_shape();  // W = 0 at t = 0 to the first shape
  const FormationProblem problem = prepare_formation(s);
  SimulationOptions o;
  o.dt = 0.01;
  o.duration = 20.0;
  o.converged_below = 1e-6;
  const FormationResult result = simulate_formation(problem, s.start.positions, o, 1);
  EXPECT_EQ(result.status, RunStatus::converged);
  EXPECT_GT(result.steps, 200);
  EXPECT_EQ(result.shape, 1);
  EXPECT_LT(formation_error(result.final_positions, triangle_shape()), 1e-6);
}

TEST(Schedule, FormationScheduleRejectsMismatchedShapes) {
  FormationScenario s = schedule_scenario(DistanceCoupledFormation::name);
  s.schedule[1].formation = Eigen::MatrixXd(2, 3);
  s.schedule[1].formation << 0, 1, 0, 0, 0, 1;
  EXPECT_THROW(prepare_formation(s), std::invalid_argument);
  FormationScenario late = schedule_scenario(GradientFormation::name);
  late.schedule[1].t = 0.0;
  const FormationProblem problem = prepare_formation(late);
  EXPECT_THROW(simulate_formation(problem, late.start.positions, SimulationOptions{}, 1),
               std::invalid_argument);
}
