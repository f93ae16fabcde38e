// Agent models (include/dcoupling/control/agent_model.hpp): the simulators' trajectories for the
// double integrator and the unicycle against literal implementations written here, the
// unicycle's ranging point against the single integrator's closed form, and located errors
// for the agent_model keys.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <map>
#include <sstream>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "dcoupling/analysis/formation_linearization.hpp"
#include "dcoupling/control/formation_controller.hpp"
#include "dcoupling/scenario/detail/summary_json.hpp"
#include "dcoupling/scenario/formation_output.hpp"
#include "dcoupling/scenario/homing_output.hpp"
#include "dcoupling/scenario/scenario.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/homing_scenario.hpp"
#include "eigen_testing.hpp"
#include "formation_law_fixtures.hpp"
#include "oracles/literal_formation_controller.hpp"

using namespace dcoupling;
using ::testing::HasSubstr;

namespace {

constexpr double kPi = 3.14159265358979323846;

// The paper's estimate x̃ = K (h - b) over all pairs, assembled literally (eq:policy_components).
struct LiteralEstimator {
  explicit LiteralEstimator(const Eigen::MatrixXd& anchors) : a(anchors) {
    const int p = static_cast<int>(a.cols());
    const int rows = p * (p - 1) / 2;
    A.resize(rows, a.rows());
    b.resize(rows);
    int r = 0;
    for (int i = 0; i < p; ++i)
      for (int j = i + 1; j < p; ++j, ++r) {
        A.row(r) = -2.0 * (a.col(i) - a.col(j)).transpose();
        b[r] = a.col(i).squaredNorm() - a.col(j).squaredNorm();
      }
    K = (A.transpose() * A).inverse() * A.transpose();
  }
  Eigen::VectorXd operator()(const Eigen::VectorXd& x) const {
    const int p = static_cast<int>(a.cols());
    Eigen::VectorXd h(b.size());
    int r = 0;
    for (int i = 0; i < p; ++i)
      for (int j = i + 1; j < p; ++j, ++r) h[r] = (x - a.col(i)).squaredNorm() - (x - a.col(j)).squaredNorm();
    return K * (h - b);
  }
  Eigen::MatrixXd a, A, K;
  Eigen::VectorXd b;
};

struct Sample {
  double t;
  Eigen::VectorXd position, columns;
};

class AgentRecorder : public HomingObserver {
 public:
  void on_sample(double t, int agent, const Eigen::VectorXd& position, const Eigen::VectorXd&,
                 double) override {
    if (agent == 0) samples.push_back({t, position, pending});
  }
  void on_state_columns(double, int agent, const Eigen::VectorXd& columns) override {
    if (agent == 0) pending = columns;
  }
  std::vector<Sample> samples;
  Eigen::VectorXd pending;
};

HomingScenario homing_base() {
  HomingScenario s;
  s.believed_anchors.resize(2, 4);
  s.believed_anchors << -5, 5, 0, 1, -5, -5, 5, 2;
  s.world_T_anchor = AffineTransform::identity(2);
  s.gain = -2.0 * Eigen::MatrixXd::Identity(2, 2);
  s.pairs = PairSet::all_pairs();
  s.starts = Eigen::Vector2d(3, 4);
  s.targets = Eigen::Vector2d(-1, 0.5);
  return s;
}

SimulationOptions euler(double duration, double dt = 0.01) {
  SimulationOptions o;
  o.dt = dt;
  o.duration = duration;
  o.converged_below = 0.0;
  return o;
}

double wrapped_degrees(double radians) { return std::remainder(radians, 2.0 * kPi) * 180.0 / kPi; }

}  // namespace

TEST(AgentModel, DoubleIntegratorHomingFollowsTheLiteralEulerRecursion) {
  HomingScenario s = homing_base();
  const Eigen::Matrix2d D = (Eigen::Matrix2d() << 3.0, 0.5, 0.0, 2.0).finished();
  s.model = DoubleIntegratorBody{.damping = D};
  const PreparedHoming prepared = prepare_homing(s);
  AgentRecorder recorder;
  const SimulationOptions o = euler(2.0);
  simulate_homing(prepared.problem, prepared.agents, o, 1, &recorder);

  const LiteralEstimator estimate(s.believed_anchors);
  Eigen::Vector2d x = s.starts.col(0), v = Eigen::Vector2d::Zero();
  ASSERT_EQ(recorder.samples.size(), 201u);
  for (std::size_t k = 0; k < recorder.samples.size(); ++k) {
    const Sample& got = recorder.samples[k];
    ASSERT_EIGEN_NEAR(got.position, Eigen::VectorXd(x), 1e-10) << "step " << k;
    ASSERT_EIGEN_NEAR(got.columns, Eigen::VectorXd(v), 1e-10) << "step " << k;
    const Eigen::Vector2d u = s.gain * (estimate(x) - s.targets.col(0));
    const Eigen::Vector2d a = u - D * v;
    x += o.dt * v;
    v += o.dt * a;
  }
}

TEST(AgentModel, UnicycleHomingFollowsTheLiteralEulerRecursionWithBothLimits) {
  HomingScenario s = homing_base();
  s.model = UnicycleBody{.offset = 0.3, .max_speed = 0.8, .max_turn_rate = 1.0};
  s.headings = Eigen::VectorXd::Constant(1, 120.0 * kPi / 180.0);
  const PreparedHoming prepared = prepare_homing(s);
  AgentRecorder recorder;
  const SimulationOptions o = euler(6.0);
  simulate_homing(prepared.problem, prepared.agents, o, 1, &recorder);

  const LiteralEstimator estimate(s.believed_anchors);
  const double l = 0.3;
  double theta = 120.0 * kPi / 180.0;
  double ax = 3 - l * std::cos(theta), ay = 4 - l * std::sin(theta);  // the axle behind p(0) = (3, 4)
  bool speed_clipped = false, turn_clipped = false;
  ASSERT_EQ(recorder.samples.size(), 601u);
  for (std::size_t k = 0; k < recorder.samples.size(); ++k) {
    const Eigen::Vector2d p(ax + l * std::cos(theta), ay + l * std::sin(theta));
    const Sample& got = recorder.samples[k];
    ASSERT_EIGEN_NEAR(got.position, Eigen::VectorXd(p), 1e-10) << "step " << k;
    ASSERT_EQ(got.columns.size(), 1);
    ASSERT_NEAR(got.columns[0], wrapped_degrees(theta), 1e-8) << "step " << k;
    const Eigen::Vector2d u = s.gain * (estimate(p) - s.targets.col(0));
    double speed = std::cos(theta) * u[0] + std::sin(theta) * u[1];
    double turn = (-std::sin(theta) * u[0] + std::cos(theta) * u[1]) / l;
    if (std::abs(speed) > 0.8) speed = std::copysign(0.8, speed), speed_clipped = true;
    if (std::abs(turn) > 1.0) turn = std::copysign(1.0, turn), turn_clipped = true;
    ax += o.dt * speed * std::cos(theta);
    ay += o.dt * speed * std::sin(theta);
    theta += o.dt * turn;
  }
  EXPECT_TRUE(speed_clipped);  // the limits were exercised, not only declared
  EXPECT_TRUE(turn_clipped);
}

// Unsaturated, the inverse map makes p' = u exactly: p(t) = x* + e^{alpha t} (p(0) - x*)
// (Proposition 1's solution), whatever the heading.
TEST(AgentModel, UnsaturatedUnicycleRangingPointFollowsTheSingleIntegratorSolution) {
  for (const double heading_deg : {0.0, 90.0, -150.0}) {
    HomingScenario s = homing_base();
    s.model = UnicycleBody{.offset = 0.5};
    s.headings = Eigen::VectorXd::Constant(1, heading_deg * kPi / 180.0);
    const PreparedHoming prepared = prepare_homing(s);
    AgentRecorder recorder;
    SimulationOptions o = euler(3.0, 0.001);  // |omega| reaches |u| / offset = 17 rad/s at the start
    o.integrator = Integrator::rk4;
    simulate_homing(prepared.problem, prepared.agents, o, 1, &recorder);
    const Eigen::Vector2d start(3, 4), target = s.targets.col(0);
    for (const Sample& got : recorder.samples) {
      const Eigen::Vector2d expected = target + std::exp(-2.0 * got.t) * (start - target);
      ASSERT_EIGEN_NEAR(got.position, Eigen::VectorXd(expected), 1e-8)
          << "t " << got.t << " heading " << heading_deg;
    }
  }
}

TEST(AgentModel, SingleIntegratorSpeedLimitClipsTheCommandNorm) {
  HomingScenario s = homing_base();
  s.model = SingleIntegratorBody{.max_speed = 1.5};
  const PreparedHoming prepared = prepare_homing(s);
  AgentRecorder recorder;
  const SimulationOptions o = euler(4.0);
  simulate_homing(prepared.problem, prepared.agents, o, 1, &recorder);
  const LiteralEstimator estimate(s.believed_anchors);
  Eigen::Vector2d x = s.starts.col(0);
  for (std::size_t k = 0; k < recorder.samples.size(); ++k) {
    ASSERT_EIGEN_NEAR(recorder.samples[k].position, Eigen::VectorXd(x), 1e-10) << "step " << k;
    EXPECT_EQ(recorder.samples[k].columns.size(), 0);
    Eigen::Vector2d u = s.gain * (estimate(x) - s.targets.col(0));
    if (u.norm() > 1.5) u *= 1.5 / u.norm();
    x += o.dt * u;
  }
  // The first step moves exactly max_speed dt (|u(0)| = 2 |p(0) - x_eq| = 8.5 > 1.5).
  EXPECT_NEAR((recorder.samples[1].position - recorder.samples[0].position).norm(), 1.5 * o.dt, 1e-14);
}

namespace {

class GroupRecorder : public FormationObserver {
 public:
  void on_sample(double, const Eigen::MatrixXd& positions, const Eigen::MatrixXd*, double) override {
    positions_.push_back(positions);
    columns_.push_back(pending);
  }
  void on_state_columns(double, const Eigen::MatrixXd& columns) override { pending = columns; }
  std::vector<Eigen::MatrixXd> positions_, columns_;
  Eigen::MatrixXd pending;
};

FormationScenario square(std::string_view law) {
  FormationScenario s;
  s.formation.resize(2, 4);
  s.formation << 0, 10, 10, 0, 0, 0, 10, 10;
  s.law = dcoupling::testing::law_named(law, -2.0 * Eigen::MatrixXd::Identity(2, 2), 0.01);
  s.start.perturbation = 2.0;
  return s;
}

}  // namespace

TEST(AgentModel, DoubleIntegratorFormationFollowsTheLiteralRecursion) {
  FormationScenario s = square(DistanceCoupledFormation::name);
  s.model = DoubleIntegratorBody{.damping = 2.5 * Eigen::MatrixXd::Identity(2, 2)};
  const FormationProblem problem = prepare_formation(s);
  const Eigen::MatrixXd start = formation_start(s, 7);
  GroupRecorder recorder;
  const SimulationOptions o = euler(1.5);
  const FormationResult result = simulate_formation(problem, start, o, 7, &recorder);

  const oracles::LiteralFormationController literal(std::get<DistanceCoupledFormation>(problem.controller));
  Eigen::MatrixXd X = start, V = Eigen::MatrixXd::Zero(2, 4);
  ASSERT_EQ(recorder.positions_.size(), 151u);
  for (std::size_t k = 0; k < recorder.positions_.size(); ++k) {
    ASSERT_EIGEN_NEAR(recorder.positions_[k], X, 1e-9) << "step " << k;
    ASSERT_EIGEN_NEAR(recorder.columns_[k], V, 1e-9) << "step " << k;
    const Eigen::MatrixXd U = literal.command(oracles::LiteralFormationController::exact_distances(X));
    const Eigen::MatrixXd A = U - 2.5 * V;
    X += o.dt * V;
    V += o.dt * A;
  }
  EXPECT_EIGEN_NEAR(result.final_positions, recorder.positions_.back(), 0.0);
}

TEST(AgentModel, UnicycleGradientFormationFollowsTheLiteralRecursion) {
  FormationScenario s = square(GradientFormation::name);
  s.model = UnicycleBody{.offset = 0.25};
  s.start.headings = (Eigen::VectorXd(4) << 0.0, 1.0, -2.0, 3.0).finished();
  const FormationProblem problem = prepare_formation(s);
  const Eigen::MatrixXd start = formation_start(s, 3);
  GroupRecorder recorder;
  const SimulationOptions o = euler(2.0);
  simulate_formation(problem, start, o, 3, &recorder);

  const double l = 0.25, k_gain = 0.01;
  Eigen::MatrixXd axle(2, 4);
  Eigen::VectorXd theta = s.start.headings;
  for (int i = 0; i < 4; ++i)
    axle.col(i) = start.col(i) - l * Eigen::Vector2d(std::cos(theta[i]), std::sin(theta[i]));
  for (std::size_t step = 0; step < recorder.positions_.size(); ++step) {
    Eigen::MatrixXd P(2, 4);
    for (int i = 0; i < 4; ++i)
      P.col(i) = axle.col(i) + l * Eigen::Vector2d(std::cos(theta[i]), std::sin(theta[i]));
    ASSERT_EIGEN_NEAR(recorder.positions_[step], P, 1e-9) << "step " << step;
    for (int i = 0; i < 4; ++i)
      ASSERT_NEAR(recorder.columns_[step](0, i), wrapped_degrees(theta[i]), 1e-7) << "step " << step;
    for (int i = 0; i < 4; ++i) {
      Eigen::Vector2d u = Eigen::Vector2d::Zero();
      for (int j = 0; j < 4; ++j) {
        if (j == i) continue;
        const double target = (s.formation.col(i) - s.formation.col(j)).squaredNorm();
        u -= k_gain * ((P.col(i) - P.col(j)).squaredNorm() - target) * (P.col(i) - P.col(j));
      }
      const double c = std::cos(theta[i]), sn = std::sin(theta[i]);
      const double speed = c * u[0] + sn * u[1], turn = (-sn * u[0] + c * u[1]) / l;
      axle(0, i) += o.dt * speed * c;
      axle(1, i) += o.dt * speed * sn;
      theta[i] += o.dt * turn;
    }
  }
  EXPECT_EQ(recorder.positions_.size(), 201u);
}

TEST(AgentModel, ModelColumnsAndTheirHeaders) {
  AgentModel single;
  EXPECT_EQ(single.state_size(3), 3);
  EXPECT_TRUE(single.state_column_names(3).empty());
  AgentModel twice = DoubleIntegratorBody{.damping = Eigen::MatrixXd::Identity(3, 3)};
  EXPECT_EQ(twice.state_size(3), 6);
  EXPECT_EQ(twice.state_column_names(3), (std::vector<std::string>{"vx", "vy", "vz"}));
  AgentModel unicycle = UnicycleBody{.offset = 0.2};
  EXPECT_EQ(unicycle.state_size(2), 3);
  EXPECT_EQ(unicycle.state_column_names(2), std::vector<std::string>{"heading"});
  EXPECT_EQ(scenario::trajectory_header(2, true, unicycle.state_column_names(2)),
            "t,agent,x,y,est_x,est_y,heading\n");
  EXPECT_EQ(scenario::trajectory_header(3, false, twice.state_column_names(3)), "t,agent,x,y,z,vx,vy,vz\n");
  EXPECT_EQ(scenario::trajectory_header(2, true, {}), "t,agent,x,y,est_x,est_y\n");
}

namespace {

std::string error_of(const std::string& text) {
  try {
    scenario::parse_scenario(scenario::load_yaml_text(text, "test.yaml"));
  } catch (const io::InputError& e) {
    return e.what();
  }
  return "(accepted)";
}

const std::string kHoming =
    "task: homing\nanchors: [[-5, -5], [5, -5], [0, 5]]\ncontroller: {gain: -5}\n"
    "agents: [{start: [3, 4]}]\n";
const std::string kFormation =
    "task: formation\nformation: [[0, 0], [10, 0], [10, 10], [0, 10]]\ncontroller: {gain: -5}\n";

}  // namespace

TEST(AgentModelScenario, ReadsEveryKey) {
  const scenario::Scenario h = scenario::parse_scenario(scenario::load_yaml_text(
      kHoming + "agent_model: {dynamics: unicycle, offset: 0.2, max_speed: 1.5, max_turn_rate: 3}\n",
      "t.yaml"));
  const auto* unicycle = h.homing().model.as<UnicycleBody>();
  ASSERT_NE(unicycle, nullptr);
  EXPECT_EQ(h.homing().model.name(), "unicycle");
  EXPECT_EQ(unicycle->offset, 0.2);
  EXPECT_EQ(unicycle->max_speed, 1.5);
  EXPECT_EQ(unicycle->max_turn_rate, 3.0);
  const scenario::Scenario f = scenario::parse_scenario(
      scenario::load_yaml_text(kFormation + "start: {perturbation: 1, heading: [0, 90, 180, -90]}\n"
                                            "agent_model: {dynamics: unicycle, offset: 0.5}\n",
                               "t.yaml"));
  ASSERT_EQ(f.formation().start.headings.size(), 4);
  EXPECT_DOUBLE_EQ(f.formation().start.headings[1], kPi / 2);
  const scenario::Scenario d = scenario::parse_scenario(scenario::load_yaml_text(
      kFormation +
          "start: {perturbation: 1}\nagent_model: {dynamics: double-integrator, damping: [[3, 0], [1, 2]]}\n",
      "t.yaml"));
  ASSERT_NE(d.formation().model.as<DoubleIntegratorBody>(), nullptr);
  EXPECT_EQ(d.formation().model.as<DoubleIntegratorBody>()->damping,
            (Eigen::MatrixXd(2, 2) << 3, 0, 1, 2).finished());
  const scenario::Scenario plain = scenario::parse_scenario(scenario::load_yaml_text(kHoming, "t.yaml"));
  EXPECT_NE(plain.homing().model.as<SingleIntegratorBody>(), nullptr);
  EXPECT_FALSE(plain.homing().model.saturates());
}

TEST(AgentModelScenario, LocatedErrors) {
  EXPECT_THAT(error_of(kHoming + "agent_model: {dynamics: rocket}\n"), HasSubstr("test.yaml:5:"));
  EXPECT_THAT(error_of(kHoming + "agent_model: {dynamics: rocket}\n"), HasSubstr("agent_model.dynamics"));
  EXPECT_THAT(error_of(kHoming + "agent_model: {dynamics: double-integrator}\n"),
              HasSubstr("agent_model.damping"));
  EXPECT_THAT(error_of(kHoming + "agent_model: {dynamics: unicycle, offset: 0.2, damping: 3}\n"),
              HasSubstr("'damping' belongs to dynamics: double-integrator"));
  EXPECT_THAT(
      error_of(kHoming + "agent_model: {max_turn_rate: 3}\n"),
      HasSubstr(
          "'max_turn_rate' belongs to dynamics: unicycle, not dynamics: single-integrator (the default)"));
  EXPECT_THAT(error_of(kHoming + "agent_model: {dynamics: unicycle, offset: 0}\n"),
              HasSubstr("agent_model.offset"));
  EXPECT_THAT(error_of(kHoming + "agent_model: {dynamics: unicycle}\n"), HasSubstr("agent_model.offset"));
  EXPECT_THAT(error_of(kHoming + "agent_model: {max_speed: -1}\n"), HasSubstr("agent_model.max_speed"));
  EXPECT_THAT(error_of(kHoming + "agent_model: {dynamics: double-integrator, damping: [[1, 2]]}\n"),
              HasSubstr("agent_model.damping"));
  EXPECT_THAT(error_of(kHoming + "agent_model: {dynamicz: unicycle}\n"), HasSubstr("dynamics"));
  EXPECT_THAT(error_of("task: homing\nanchors: [[-5, -5, 0], [5, -5, 0], [0, 5, 0], [0, 0, 5]]\n"
                       "controller: {gain: -5}\nagents: [{start: [3, 4, 1]}]\n"
                       "agent_model: {dynamics: unicycle, offset: 0.2}\n"),
              HasSubstr("test.yaml:5:"));
  EXPECT_THAT(error_of("task: homing\nanchors: [[-5, -5], [5, -5], [0, 5]]\ncontroller: {gain: -5}\n"
                       "agents: [{start: [3, 4], heading: 30}]\n"),
              HasSubstr("agents[0].heading"));
  EXPECT_THAT(error_of(kFormation + "start: {perturbation: 1, heading: [0, 90]}\n"
                                    "agent_model: {dynamics: unicycle, offset: 0.5}\n"),
              HasSubstr("start.heading"));
  EXPECT_THAT(error_of(kFormation + "start: {perturbation: 1, heading: 10}\n"), HasSubstr("start.heading"));
}

// The double integrator's prediction: [[0, I], [C T^T, -D]]. With C = alpha I, D = d I and
// T a rotation by theta its eigenvalues solve lambda^2 + d lambda - alpha e^{-+i theta} = 0
// (closed form, independent of the library's matrix), and the simulation agrees with the
// verdict on both sides: theta = 60 degrees is stable for the single integrator (cos > 0)
// but unstable with d = 0.5, stable with d = 3.
TEST(AgentModel, DoubleIntegratorHomingPredictionMatchesTheClosedFormAndTheSimulation) {
  const double alpha = -2.0, theta = 60.0 * kPi / 180.0;
  for (const double d : {0.5, 3.0}) {
    HomingScenario s = homing_base();
    s.world_T_anchor = {rotation_2d(60.0), Eigen::Vector2d(0.5, -0.5)};
    s.model = DoubleIntegratorBody{.damping = d * Eigen::MatrixXd::Identity(2, 2)};
    const PreparedHoming prepared = prepare_homing(s);
    std::vector<std::complex<double>> expected;
    for (const double sign : {1.0, -1.0}) {
      const std::complex<double> mu = alpha * std::polar(1.0, -sign * theta);
      const std::complex<double> root = std::sqrt(d * d + 4.0 * mu);
      expected.push_back((-d + root) / 2.0);
      expected.push_back((-d - root) / 2.0);
    }
    ASSERT_EQ(prepared.prediction.eigenvalues.size(), 4u);
    for (const auto& z : expected) {
      double nearest = 1e9;
      for (const auto& got : prepared.prediction.eigenvalues) nearest = std::min(nearest, std::abs(got - z));
      EXPECT_LT(nearest, 1e-12) << "d " << d << " missing " << z;
    }
    const bool stable = std::all_of(expected.begin(), expected.end(), [](auto z) { return z.real() < 0; });
    EXPECT_EQ(prepared.prediction.verdict, stable ? Verdict::stable : Verdict::unstable) << "d " << d;
    EXPECT_EQ(stable, d == 3.0);
    SimulationOptions o = euler(150.0);  // the slowest mode decays like e^{-0.22 t} at d = 3
    o.converged_below = 1e-9;
    const HomingResult r = simulate_homing(prepared.problem, prepared.agents, o, 1);
    EXPECT_EQ(r.status, stable ? RunStatus::converged : RunStatus::diverged) << "d " << d;
    if (stable) {
      EXPECT_LT((r.agents[0].final_position - prepared.agents[0].equilibrium).norm(), 1e-4);
    }
  }
  // The single integrator on the same anchors is stable (the paper's cos theta > 0).
  HomingScenario s = homing_base();
  s.world_T_anchor = {rotation_2d(60.0), Eigen::Vector2d(0.5, -0.5)};
  EXPECT_EQ(prepare_homing(s).prediction.verdict, Verdict::stable);
}

// Formation, distance-coupled, C = alpha I: the single-integrator loop has eigenvalues
// 2 alpha (n(n+1)/2), alpha (n(m - n - 1)) and 0 (rigid motions); the double integrator's
// are the roots of lambda^2 + d lambda - mu for each, with the rigid zeros kept (set aside).
TEST(AgentModel, DoubleIntegratorFormationPredictionLiftsEveryMode) {
  FormationScenario s = square(DistanceCoupledFormation::name);
  const double alpha = -2.0, d = 1.5;
  s.model = DoubleIntegratorBody{.damping = d * Eigen::MatrixXd::Identity(2, 2)};
  const FormationProblem problem = prepare_formation(s);
  const auto prediction = predict_formation(problem, s, euler(1.0), formation_start(s, 1));
  ASSERT_TRUE(prediction);
  const auto& eig = prediction->at_target.eigenvalues;
  ASSERT_EQ(eig.size(), 16u);
  auto count_near = [&](std::complex<double> z) {
    return std::count_if(eig.begin(), eig.end(), [&](auto e) { return std::abs(e - z) < 1e-6; });
  };
  for (const double mu : {2.0 * alpha, alpha}) {
    const std::complex<double> root = std::sqrt(std::complex<double>(d * d + 4.0 * mu));
    const long multiplicity = mu == 2.0 * alpha ? 3 : 2;  // n(n+1)/2 = 3, n(m - n - 1) = 2
    EXPECT_EQ(count_near((-d + root) / 2.0), multiplicity) << "mu " << mu;
    EXPECT_EQ(count_near((-d - root) / 2.0), multiplicity) << "mu " << mu;
  }
  EXPECT_EQ(count_near(0.0), 3);  // the rigid motions at rest
  EXPECT_EQ(count_near(-d), 3);   // ... and their velocities, damped
  EXPECT_EQ(prediction->at_target.verdict, Verdict::stable);
}

// The group functions the formation step calls are the per-agent ones, column by column,
// to the last bit, for every body (the double integrator's by blocks).
TEST(AgentModel, GroupFunctionsEqualThePerAgentOnes) {
  Rng rng(11);
  for (int body = 0; body < 5; ++body) {
    AgentModel model;
    const int n = body == 3 ? 3 : body == 4 ? 4 : 2;
    Eigen::MatrixXd D(n, n);
    for (Eigen::Index i = 0; i < D.size(); ++i) D.data()[i] = rng.uniform(-1, 3);
    if (body == 1 || body == 3 || body == 4)
      model = DoubleIntegratorBody{.damping = D};
    else if (body == 2)
      model = UnicycleBody{.offset = 0.3, .max_speed = 0.8, .max_turn_rate = 2.0};
    const int m = 7, rows = model.state_size(n);
    Eigen::MatrixXd states(rows, m), commands(n, m);
    for (Eigen::Index i = 0; i < states.size(); ++i) states.data()[i] = rng.uniform(-2, 2);
    for (Eigen::Index i = 0; i < commands.size(); ++i) commands.data()[i] = rng.uniform(-2, 2);
    Eigen::MatrixXd points(n, m), derivatives(rows, m), point(n, 1), derivative(rows, 1);
    model.ranging_points(states, points);
    model.derivatives(states, commands, derivatives);
    // The forms that keep the unicycle's (cos, sin) between the two calls.
    Eigen::MatrixXd headings(2, m), points_kept(n, m), derivatives_kept(rows, m);
    model.ranging_points(states, points_kept, headings);
    model.derivatives(states, commands, derivatives_kept, headings);
    for (int k = 0; k < m; ++k) {
      model.ranging_point(states.col(k), point.col(0));
      model.derivative(states.col(k), commands.col(k), derivative.col(0));
      EXPECT_EQ(points.col(k), point.col(0)) << "body " << body << ", agent " << k;
      EXPECT_EQ(derivatives.col(k), derivative.col(0)) << "body " << body << ", agent " << k;
      EXPECT_EQ(points_kept.col(k), point.col(0)) << "body " << body << ", agent " << k;
      EXPECT_EQ(derivatives_kept.col(k), derivative.col(0)) << "body " << body << ", agent " << k;
      if (model.as<DoubleIntegratorBody>()) {  // x' = v, v' = u - D v, written here
        const Eigen::VectorXd v = states.col(k).tail(n);
        EXPECT_EIGEN_NEAR(derivative.col(0).head(n), v, 0.0) << "body " << body;
        EXPECT_EIGEN_NEAR(derivative.col(0).tail(n), commands.col(k) - D * v, 1e-14) << "body " << body;
      }
    }
  }
}

// Dropouts: the subset estimators prepared once (prepare_formation / prepare_homing) give the
// runs built per call gave, bit for bit, for a formation_schedule of two shapes and for homing.
TEST(AgentModel, SubsetEstimatorsPreparedOnceGiveTheBytesOfThoseBuiltPerCall) {
  FormationScenario f;
  f.formation = (Eigen::MatrixXd(2, 5) << 0, 4, 4, 0, 2, 0, 0, 4, 4, 6).finished();
  f.schedule = {{0.0, (Eigen::MatrixXd(2, 5) << 0, 3, 6, 3, 0, 0, 0, 0, 3, 3).finished()},
                {0.5, f.formation}};
  f.law = DistanceCoupledParameters{-1.0 * Eigen::MatrixXd::Identity(2, 2), PairSet::all_pairs()};
  f.start.perturbation = 0.5;
  f.noise = NoiseModel::uniform(0.02);
  f.noise.dropout = 0.3;
  FormationProblem prepared = prepare_formation(f);
  ASSERT_EQ(prepared.subset_estimators.size(), 2u);
  FormationProblem per_call = prepared;
  per_call.subset_estimators.clear();
  const Eigen::MatrixXd start = formation_start(f, 3);
  const SimulationOptions o = euler(1.0);
  const FormationResult a = simulate_formation(prepared, start, o, 5),
                        b = simulate_formation(per_call, start, o, 5);
  EXPECT_EQ(a.shape, 1);
  EXPECT_EQ(a.final_positions, b.final_positions);
  EXPECT_EQ(a.final_W, b.final_W);
  EXPECT_NE(a.final_positions, start);

  // A prepared set left from other shapes (the schedule's first shape swapped after preparing,
  // same size) is not used: the run is the per-call one of the new shapes.
  FormationProblem stale = prepared;
  std::swap(stale.schedule[0].controller, stale.schedule[1].controller);
  FormationProblem fresh = stale;
  fresh.subset_estimators.clear();
  const FormationResult e = simulate_formation(stale, start, o, 5),
                        g = simulate_formation(fresh, start, o, 5);
  EXPECT_EQ(e.final_positions, g.final_positions);
  EXPECT_NE(e.final_positions, a.final_positions);

  HomingScenario h = homing_base();
  h.noise = NoiseModel::uniform(0.02);
  h.noise.dropout = 0.3;
  PreparedHoming homing = prepare_homing(h);
  ASSERT_TRUE(homing.problem.subsets.has_value());
  const HomingResult c = simulate_homing(homing.problem, homing.agents, o, 9);
  homing.problem.subsets.reset();
  const HomingResult d = simulate_homing(homing.problem, homing.agents, o, 9);
  EXPECT_EQ(c.agents[0].final_position, d.agents[0].final_position);
  EXPECT_EQ(c.agents[0].final_V, d.agents[0].final_V);
}

// The list of bodies (control/agent_model.hpp) as scenario files see it: every body's name
// parses (with the keys it requires, below: a body added to the list without its line here
// fails), check and summary.json name it back with its max_speed, and an unknown name's error
// lists every name.
TEST(AgentBodyRegistry, EveryBodyParsesByNameAndComesBackInSummaryAndCheck) {
  const std::map<std::string_view, std::string> required = {{SingleIntegratorBody::name, ""},
                                                            {DoubleIntegratorBody::name, ", damping: 2"},
                                                            {UnicycleBody::name, ", offset: 0.2"}};
  const std::vector<std::string_view> names = body_names();
  ASSERT_EQ(names.size(), std::variant_size_v<AgentBodyVariant>);
  ASSERT_EQ(names.front(), SingleIntegratorBody::name);  // the default: no agent_model key
  for (const std::string_view name : names) {
    ASSERT_TRUE(required.count(name)) << name << ": give its required keys in this test";
    const scenario::Scenario s = scenario::parse_scenario(
        scenario::load_yaml_text(kHoming + "agent_model: {dynamics: " + std::string(name) +
                                     ", max_speed: 1.5" + required.at(name) + "}\n",
                                 "t.yaml"));
    const AgentModel& model = s.homing().model;
    EXPECT_EQ(model.name(), name);
    EXPECT_EQ(model.max_speed(), 1.5) << name;
    EXPECT_EQ(model.body.index(),
              static_cast<std::size_t>(std::find(names.begin(), names.end(), name) - names.begin()));
    ASSERT_TRUE(scenario::writes_agent_model(model)) << name;  // saturated: never the paper's plain body
    const nlohmann::json summary = scenario::agent_model_json(model);
    EXPECT_EQ(summary.at("dynamics"), std::string(name));
    EXPECT_EQ(summary.at("max_speed"), 1.5) << name;
    std::ostringstream check;
    scenario::write_agent_model_check(model, check);
    EXPECT_THAT(check.str(), HasSubstr("  agent model " + std::string(name) + ","));
    EXPECT_THAT(check.str(), HasSubstr("max_speed 1.5"));
    EXPECT_THAT(check.str(), HasSubstr("prediction: " + model.prediction_note()));
  }
  const std::string unknown = error_of(kHoming + "agent_model: {dynamics: rocket}\n");
  for (const std::string_view name : names) EXPECT_THAT(unknown, HasSubstr(std::string(name))) << unknown;
}
