// Sampled-data control with delay (control.period, control.delay): the lifted loop's
// eigenvalues, verdicts and margins against closed forms written here, the simulators
// against a literal sampled-data loop (zero-order hold, ring of delayed commands), and
// located errors for the control keys.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <string>
#include <vector>

#include "dcoupling/analysis/formation_linearization.hpp"
#include "dcoupling/analysis/sampled_loop.hpp"
#include "dcoupling/io/input_error.hpp"
#include "dcoupling/scenario/detail/summary_json.hpp"
#include "dcoupling/scenario/homing_output.hpp"
#include "dcoupling/scenario/scenario.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/homing_scenario.hpp"
#include "eigen_testing.hpp"
#include "formation_law_fixtures.hpp"
#include "library_bodies.hpp"

using namespace dcoupling;
using ::testing::HasSubstr;

namespace {

constexpr double kPi = 3.14159265358979323846;

// x_{k+1} = x_k - a x_{k-d} (a > 0) is Schur stable iff a < 2 sin(pi / (2 (2 d + 1))): the
// classical bound for the delayed first-order recursion (d = 0: a < 2; d = 1: a < 1).
double delayed_bound(int d) { return 2.0 * std::sin(kPi / (2.0 * (2.0 * d + 1.0))); }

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
  // Out of line: inlined into a loop over a known 2-vector, GCC 12 reports a bogus -Warray-bounds.
  [[gnu::noinline]] Eigen::VectorXd operator()(const Eigen::VectorXd& x) const {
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

class FormationRecorder : public FormationObserver {
 public:
  void on_sample(double t, const Eigen::MatrixXd& positions, const Eigen::MatrixXd*, double) override {
    times.push_back(t);
    positions_.push_back(positions);
  }
  std::vector<double> times;
  std::vector<Eigen::MatrixXd> positions_;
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

SampledLoopPrediction homing_sampled(double c, double period, int delay, const AgentModel& model = {}) {
  HomingScenario s = homing_base();
  s.gain = -c * Eigen::MatrixXd::Identity(2, 2);
  s.model = model;
  s.control = {period, delay};
  const PreparedHoming prepared = prepare_homing(s);
  EXPECT_TRUE(prepared.prediction.sampled.has_value());
  return *prepared.prediction.sampled;
}

// The largest distance from an expected root to its nearest unused computed one (multisets).
double root_mismatch(const std::vector<std::complex<double>>& got,
                     const std::vector<std::complex<double>>& expected) {
  if (got.size() != expected.size()) return 1e300;
  std::vector<bool> used(got.size(), false);
  double worst = 0.0;
  for (const auto& e : expected) {
    std::size_t best = got.size();
    for (std::size_t i = 0; i < got.size(); ++i)
      if (!used[i] && (best == got.size() || std::abs(got[i] - e) < std::abs(got[best] - e))) best = i;
    used[best] = true;
    worst = std::max(worst, std::abs(got[best] - e));
  }
  return worst;
}

}  // namespace

// Scalar-like C Tᵀ = -c I without delay: z = 1 - T c, stable iff |1 - T c| < 1.
TEST(SampledLoop, HomingWithoutDelayIsStableIffTheEulerFactorIsInsideTheCircle) {
  const double c = 2.0;
  for (const double T : {0.1, 0.5, 0.9, 0.99, 1.01, 1.5}) {
    const SampledLoopPrediction p = homing_sampled(c, T, 0);
    const bool expected = std::abs(1.0 - T * c) < 1.0;
    EXPECT_EQ(p.verdict == Verdict::stable, expected) << "T " << T;
    ASSERT_EQ(p.eigenvalues.size(), 2u);
    for (const auto& z : p.eigenvalues)
      EXPECT_NEAR(std::abs(z - std::complex<double>(1.0 - T * c, 0.0)), 0.0, 1e-12);
    EXPECT_NEAR(p.spectral_radius, std::abs(1.0 - T * c), 1e-12);
    EXPECT_NEAR(p.largest_stable_period, 2.0 / c, 1e-6) << "T " << T;
  }
  EXPECT_EQ(homing_sampled(c, 1.0, 0).verdict, Verdict::marginal);  // z = -1 exactly
}

// Delay 1: z^2 - z + T c = 0, stable iff T c < 1; its roots in closed form.
TEST(SampledLoop, HomingWithDelayOneIsTheCompanionOfZSquaredMinusZPlusTc) {
  const double c = 4.0;
  for (const double T : {0.02, 0.1, 0.2, 0.24, 0.26, 0.4}) {
    const SampledLoopPrediction p = homing_sampled(c, T, 1);
    EXPECT_EQ(p.verdict == Verdict::stable, T * c < 1.0) << "T " << T;
    const std::complex<double> disc = std::sqrt(std::complex<double>(1.0 - 4.0 * T * c, 0.0));
    const std::complex<double> r1 = 0.5 * (1.0 + disc), r2 = 0.5 * (1.0 - disc);
    EXPECT_LT(root_mismatch(p.eigenvalues, {r1, r1, r2, r2}), 1e-7) << "T " << T;
    EXPECT_NEAR(p.largest_stable_period, 1.0 / c, 1e-6);
  }
}

// Any delay: the largest stable period is 2 sin(pi / (2 (2d + 1))) / c and the largest
// stable delay at T the largest d with T c below that bound.
TEST(SampledLoop, HomingMarginsMatchTheDelayedRecursionBound) {
  const double c = 5.0;
  for (const int d : {0, 1, 2, 3, 7}) {
    const SampledLoopPrediction p = homing_sampled(c, 0.01, d);
    ASSERT_TRUE(p.margins_computed);
    EXPECT_NEAR(p.largest_stable_period, delayed_bound(d) / c, 1e-6) << "d " << d;
  }
  for (const double T : {0.01, 0.03, 0.07, 0.15}) {
    int expected = -1;
    while (expected + 1 <= kMaxSearchedDelay && T * c < delayed_bound(expected + 1)) ++expected;
    if (T * c >= delayed_bound(0)) expected = -1;
    const SampledLoopPrediction p = homing_sampled(c, T, 0);
    EXPECT_EQ(p.largest_stable_delay, expected) << "T " << T;
    EXPECT_FALSE(p.delay_search_capped);
  }
}

// A rotated anchor frame (T = R(theta)) makes C Tᵀ = -c R(-theta): eigenvalues -c e^{∓ i theta},
// and without delay z = 1 - T c e^{∓ i theta}: stable iff T < 2 cos(theta) / c.
TEST(SampledLoop, RotatedFrameWithoutDelayMatchesTheComplexEulerFactor) {
  const double c = 2.0, theta = 50.0 * kPi / 180.0;
  HomingScenario s = homing_base();
  s.gain = -c * Eigen::MatrixXd::Identity(2, 2);
  s.world_T_anchor.linear =
      (Eigen::Matrix2d() << std::cos(theta), -std::sin(theta), std::sin(theta), std::cos(theta)).finished();
  s.control = {0.3, 0};
  const PreparedHoming prepared = prepare_homing(s);
  const auto& p = *prepared.prediction.sampled;
  const std::complex<double> lambda = -c * std::exp(std::complex<double>(0.0, theta));
  EXPECT_NEAR(p.spectral_radius, std::abs(1.0 + 0.3 * lambda), 1e-12);
  EXPECT_NEAR(p.largest_stable_period, 2.0 * std::cos(theta) / c, 1e-6);
}

// The double integrator x'' = u - delta x' with u = -c x: the exact zero-order hold of
// [[0, 1], [0, -delta]] written out here, its 2 x 2 loop Φ + Γ K against the prediction.
TEST(SampledLoop, DoubleIntegratorUsesTheExactZeroOrderHold) {
  const double c = 3.0, delta = 2.0, T = 0.2;
  DoubleIntegratorBody model{.damping = delta * Eigen::MatrixXd::Identity(2, 2)};
  const SampledLoopPrediction p = homing_sampled(c, T, 0, model);
  const double e = std::exp(-delta * T);
  Eigen::Matrix2d Phi;
  Phi << 1.0, (1.0 - e) / delta, 0.0, e;
  const Eigen::Vector2d Gamma((T - (1.0 - e) / delta) / delta, (1.0 - e) / delta);
  const Eigen::Matrix2d loop = Phi + Gamma * Eigen::RowVector2d(-c, 0.0);
  const double tr = loop.trace(), det = loop.determinant();
  const std::complex<double> disc = std::sqrt(std::complex<double>(tr * tr - 4.0 * det, 0.0));
  EXPECT_LT(root_mismatch(p.eigenvalues,
                          {0.5 * (tr + disc), 0.5 * (tr + disc), 0.5 * (tr - disc), 0.5 * (tr - disc)}),
            1e-7);
  EXPECT_EQ(p.verdict, Verdict::stable);

  // A general D is lifted whole; at D = delta I + a negligible off-diagonal it must agree.
  model.damping(0, 1) = 1e-9;
  const SampledLoopPrediction whole = homing_sampled(c, T, 2, model);
  model.damping(0, 1) = 0.0;
  const SampledLoopPrediction modal = homing_sampled(c, T, 2, model);
  EXPECT_THAT(whole.note, HasSubstr("general D"));
  EXPECT_THAT(modal.note, HasSubstr("delta I"));
  EXPECT_NEAR(whole.spectral_radius, modal.spectral_radius, 1e-6);
  EXPECT_NEAR(whole.largest_stable_period, modal.largest_stable_period, 1e-6);
  EXPECT_EQ(whole.largest_stable_delay, modal.largest_stable_delay);
}

TEST(SampledLoop, ExponentialMatchesTheClosedFormRotation) {
  const double w = 7.3;
  const Eigen::MatrixXd A = (Eigen::MatrixXd(2, 2) << 0.0, -w, w, 0.0).finished();
  const Eigen::MatrixXd expected =
      (Eigen::MatrixXd(2, 2) << std::cos(w), -std::sin(w), std::sin(w), std::cos(w)).finished();
  EXPECT_EIGEN_NEAR(SampledLoop::exponential(A), expected, 1e-12);
}

// Formation, C = alpha I: the transverse eigenvalues of J are 2 alpha and alpha, so the
// sampled single-integrator loop without delay is stable iff T |2 alpha| < 2, and with delay
// 1 iff T |2 alpha| < 1; the rigid motions (z = 1) are set aside.
TEST(SampledLoop, FormationMarginsFollowTheLargestTransverseEigenvalue) {
  Eigen::MatrixXd X(2, 5);
  X << 0, 10, 10, 0, 4, 0, 0, 10, 10, 3;
  const double alpha = -5.0;
  const DistanceCoupledFormation law(X, alpha * Eigen::MatrixXd::Identity(2, 2), PairSet::all_pairs());
  for (const int d : {0, 1, 2}) {
    const auto stable =
        predict_formation(law, std::nullopt, Integrator::euler, 0.01, {}, SampledControl{0.05, d});
    ASSERT_TRUE(stable && stable->sampled);
    EXPECT_NEAR(stable->sampled->largest_stable_period, delayed_bound(d) / (2.0 * -alpha), 1e-6) << "d " << d;
    EXPECT_EQ(stable->sampled->verdict,
              0.05 * 2.0 * -alpha < delayed_bound(d) ? Verdict::stable : Verdict::unstable)
        << "d " << d;
    int aside = 0;
    for (std::size_t i = 0; i < stable->sampled->eigenvalues.size(); ++i)
      if (stable->sampled->set_aside[i]) ++aside;
    EXPECT_EQ(aside, 3 * (d + 1));  // 3 rigid modes in 2-D, each z^d (z - 1)
    EXPECT_EQ(stable->sampled->eigenvalues.size(), static_cast<std::size_t>(10 * (d + 1)));
  }
}

// period = dt, delay 0, Euler: the sampled loop is the continuous Euler loop, bit for bit.
TEST(SampledSimulation, OnePeriodPerStepWithoutDelayIsTheContinuousEulerLoop) {
  for (const auto dynamics : {SingleIntegratorBody::name, DoubleIntegratorBody::name, UnicycleBody::name}) {
    HomingScenario s = homing_base();
    s.model = dcoupling::testing::body_named(dynamics, 2.0 * Eigen::MatrixXd::Identity(2, 2), 0.3);
    s.noise = NoiseModel::uniform(0.05);
    const PreparedHoming continuous = prepare_homing(s);
    s.control = {0.01, 0};
    const PreparedHoming sampled = prepare_homing(s);
    AgentRecorder a, b;
    simulate_homing(continuous.problem, continuous.agents, euler(1.0), 7, &a);
    simulate_homing(sampled.problem, sampled.agents, euler(1.0), 7, &b);
    ASSERT_EQ(a.samples.size(), b.samples.size());
    for (std::size_t k = 0; k < a.samples.size(); ++k)
      ASSERT_EQ(a.samples[k].position, b.samples[k].position) << dynamics << " step " << k;
  }
}

// A literal sampled-data loop: at every 5th step the estimate and the command, pushed into
// a list; the command applied is the one of 2 samples before (0 before it exists), held.
TEST(SampledSimulation, HomingFollowsTheLiteralSampledLoopForEveryModel) {
  const int per = 5, delay = 2;
  const double dt = 0.01;
  for (const auto dynamics : {SingleIntegratorBody::name, DoubleIntegratorBody::name, UnicycleBody::name}) {
    HomingScenario s = homing_base();
    s.model = dcoupling::testing::body_named(dynamics, 2.0 * Eigen::MatrixXd::Identity(2, 2), 0.3);
    s.control = {per * dt, delay};
    const PreparedHoming prepared = prepare_homing(s);
    AgentRecorder recorder;
    simulate_homing(prepared.problem, prepared.agents, euler(3.0, dt), 1, &recorder);

    const LiteralEstimator estimate(s.believed_anchors);
    const double l = 0.3;
    Eigen::Vector2d x = s.starts.col(0), v = Eigen::Vector2d::Zero();
    double theta = 0.0;
    if (dynamics == UnicycleBody::name) x -= Eigen::Vector2d(l, 0.0);  // the axle behind p(0)
    std::vector<Eigen::Vector2d> computed;
    Eigen::Vector2d u = Eigen::Vector2d::Zero();
    ASSERT_EQ(recorder.samples.size(), 301u);
    for (std::size_t k = 0; k < recorder.samples.size(); ++k) {
      const Eigen::Vector2d p =
          dynamics == UnicycleBody::name
              ? Eigen::Vector2d(x + l * Eigen::Vector2d(std::cos(theta), std::sin(theta)))
              : x;
      ASSERT_EIGEN_NEAR(recorder.samples[k].position, Eigen::VectorXd(p), 1e-10) << dynamics << " step " << k;
      if (k % per == 0) {
        computed.push_back(s.gain * (estimate(p) - s.targets.col(0)));
        const std::size_t sample = k / per;
        u = sample >= static_cast<std::size_t>(delay) ? computed[sample - delay] : Eigen::Vector2d::Zero();
      }
      if (dynamics == SingleIntegratorBody::name) {
        x += dt * u;
      } else if (dynamics == DoubleIntegratorBody::name) {
        const Eigen::Vector2d a = u - 2.0 * v;
        x += dt * v;
        v += dt * a;
      } else {
        const double speed = std::cos(theta) * u[0] + std::sin(theta) * u[1];
        const double turn = (-std::sin(theta) * u[0] + std::cos(theta) * u[1]) / l;
        x += dt * speed * Eigen::Vector2d(std::cos(theta), std::sin(theta));
        theta += dt * turn;
      }
    }
    // The first `delay` periods apply no command: the agent has not moved at t = 2 T - dt.
    EXPECT_EQ(recorder.samples[per * delay - 1].position, recorder.samples[0].position) << dynamics;
  }
}

// With a single integrator the hold is exact for any integrator, so at t = k T the error
// follows the lifted matrix the prediction decides on: w_k = L^k w_0.
TEST(SampledSimulation, SampleTimesFollowThePredictedLiftedMatrix) {
  HomingScenario s = homing_base();
  s.control = {0.1, 1};
  const PreparedHoming prepared = prepare_homing(s);
  AgentRecorder recorder;
  SimulationOptions o = euler(2.0, 0.01);
  o.integrator = Integrator::rk4;
  simulate_homing(prepared.problem, prepared.agents, o, 1, &recorder);
  const Eigen::MatrixXd J = s.gain;  // T = I
  const Eigen::MatrixXcd L = SampledLoop::lifted_matrix(
      Eigen::MatrixXd::Zero(2, 2), Eigen::MatrixXd::Identity(2, 2), J.cast<std::complex<double>>(), 0.1, 1);
  const Eigen::VectorXd xstar = prepared.agents[0].equilibrium;
  Eigen::VectorXcd w = Eigen::VectorXcd::Zero(4);
  w.head(2) = (s.starts.col(0) - xstar).cast<std::complex<double>>();
  for (int k = 0; k <= 20; ++k) {
    const Eigen::VectorXd e = recorder.samples[static_cast<std::size_t>(10 * k)].position - xstar;
    ASSERT_EIGEN_NEAR(e, Eigen::VectorXd(w.head(2).real()), 1e-9) << "sample " << k;
    w = L * w;
  }
}

// Formation, single integrator: a literal sampled loop on the law's own command.
TEST(SampledSimulation, FormationFollowsTheLiteralSampledLoopForBothLaws) {
  Eigen::MatrixXd X(2, 4);
  X << 0, 10, 10, 0, 0, 0, 10, 10;
  for (const std::string_view law : dcoupling::testing::kBothLaws) {
    FormationScenario f;
    f.formation = X;
    f.law = dcoupling::testing::law_named(law, -2.0 * Eigen::MatrixXd::Identity(2, 2), 0.01);
    f.start.perturbation = 2.0;
    f.control = {0.04, 1};
    const FormationProblem problem = prepare_formation(f);
    const Eigen::MatrixXd start = formation_start(f, 3);
    FormationRecorder recorder;
    simulate_formation(problem, start, euler(2.0), 3, &recorder);

    Eigen::MatrixXd x = start, u = Eigen::MatrixXd::Zero(2, 4), now(2, 4), estimates(2, 4);
    std::vector<Eigen::MatrixXd> computed;
    FormationWorkspace ws(2, 4);
    ASSERT_EQ(recorder.positions_.size(), 201u);
    for (std::size_t k = 0; k < recorder.positions_.size(); ++k) {
      ASSERT_EIGEN_NEAR(recorder.positions_[k], x, 1e-10) << law << " step " << k;
      if (k % 4 == 0) {
        if (law == DistanceCoupledFormation::name) {
          const auto& dc = std::get<DistanceCoupledFormation>(problem.controller);
          dc.estimate_exact(x, ws, estimates);
          dc.command(estimates, now);
        } else {
          std::get<GradientFormation>(problem.controller).command(x, now);
        }
        computed.push_back(now);
        u = k / 4 >= 1 ? computed[k / 4 - 1] : Eigen::MatrixXd::Zero(2, 4);
      }
      x += 0.01 * u;
    }
  }
}

TEST(SampledSimulation, AnUnevenPeriodIsRefusedByTheSimulator) {
  HomingScenario s = homing_base();
  s.control = {0.015, 0};
  const PreparedHoming prepared = prepare_homing(s);
  EXPECT_THROW(simulate_homing(prepared.problem, prepared.agents, euler(1.0), 1), std::invalid_argument);
}

namespace {

std::string scenario_error(const std::string& control, const std::string& dt = "0.01") {
  const std::string text =
      "task: homing\nanchors: [[0, 0], [10, 0], [0, 10]]\ncontroller: {gain: -5}\n"
      "agents: [{start: [1, 2]}]\nsimulation: {dt: " +
      dt + "}\ncontrol:\n" + control;
  try {
    scenario::parse_scenario(scenario::load_yaml_text(text, "bad.yaml"));
  } catch (const io::InputError& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST(SampledScenario, ControlKeysGiveLocatedErrors) {
  EXPECT_THAT(scenario_error("  period: 0.015\n"), HasSubstr("bad.yaml:7:"));
  EXPECT_THAT(scenario_error("  period: 0.015\n"), HasSubstr("whole multiple of simulation.dt = 0.01"));
  EXPECT_THAT(scenario_error("  period: 0.015\n"), HasSubstr("1.5 dt"));
  EXPECT_THAT(scenario_error("  period: 0.005\n"), HasSubstr("whole multiple"));
  EXPECT_THAT(scenario_error("  period: -0.1\n"), HasSubstr("control.period"));
  EXPECT_THAT(scenario_error("  period: 0.05\n  delay: -1\n"), HasSubstr("bad.yaml:8:"));
  EXPECT_THAT(scenario_error("  period: 0.05\n  delay: 1.5\n"), HasSubstr("control.delay"));
  EXPECT_THAT(scenario_error("  delay: 2\n"), HasSubstr("give control.period too"));
  EXPECT_THAT(scenario_error("  perod: 0.05\n"), HasSubstr("period"));
  EXPECT_EQ(scenario_error("  period: 0.05\n  delay: 2\n"), "no error");
  EXPECT_EQ(scenario_error("  period: 0.3\n", "0.1"), "no error");  // 0.3 / 0.1 = 2.9999999999999996
}

TEST(SampledScenario, SummaryPredictionIsKindSampledWithMargins) {
  const std::string text =
      "task: homing\nanchors: [[0, 0], [10, 0], [0, 10]]\ncontroller: {gain: -5}\n"
      "agents: [{start: [1, 2]}]\ncontrol: {period: 0.05, delay: 1}\n";
  const scenario::Scenario scenario = scenario::parse_scenario(scenario::load_yaml_text(text, "ok.yaml"));
  const PreparedHoming prepared = prepare_homing(scenario.homing());
  const auto json = scenario::prediction_json(prepared.prediction, prepared.agents, scenario.simulation);
  EXPECT_EQ(json["kind"], "sampled");
  EXPECT_EQ(json["verdict"], "stable");  // T c = 0.25 < 1
  EXPECT_EQ(json["continuous"]["verdict"], "stable");
  EXPECT_NEAR(json["sampled"]["largest_stable_period"].get<double>(), 1.0 / 5.0, 1e-6);
  int expected = 0;
  while (0.25 < delayed_bound(expected + 1)) ++expected;
  EXPECT_EQ(expected, 5);
  EXPECT_EQ(json["sampled"]["largest_stable_delay"].get<int>(), expected);
  EXPECT_EQ(json["sampled"]["delay"].get<int>(), 1);
  EXPECT_EQ(json["eigenvalues"].size(), 4u);
}
