// Verdicts that hold at the boundary and are never invented: the
// classifier's tolerances pinned on both sides, repeated non-defective eigenvalues judged like
// simple ones, margins against their closed forms, the discretised loop's own verdict,
// `unknown` where nothing is computed, and the reduced linearisation of large groups against
// the dense one. Every oracle below is written from the maths, not from the code.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>

#include "dcoupling/analysis/formation_linearization.hpp"
#include "dcoupling/analysis/homing_prediction.hpp"
#include "dcoupling/analysis/sampled_loop.hpp"
#include "dcoupling/analysis/stability.hpp"
#include "dcoupling/core/random.hpp"
#include "dcoupling/io/roa_output.hpp"
#include "dcoupling/scenario/detail/summary_json.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/homing_scenario.hpp"
#include "dcoupling/studies/sweep.hpp"

using namespace dcoupling;

namespace {

constexpr double kPi = std::numbers::pi;

Eigen::MatrixXd diag(std::initializer_list<double> values) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(values.size()));
  Eigen::Index i = 0;
  for (double x : values) v[i++] = x;
  return v.asDiagonal();
}

HomingScenario homing(const Eigen::MatrixXd& gain, double rotation_deg = 0.0) {
  HomingScenario s;
  s.believed_anchors.resize(2, 3);
  s.believed_anchors << -5, 5, 0, -5, -5, 5;
  s.world_T_anchor = {rotation_2d(rotation_deg), Eigen::Vector2d::Zero()};
  s.gain = gain;
  s.starts = Eigen::Vector2d(3, 4);
  s.targets = Eigen::Vector2d(0, 0);
  return s;
}

SampledLoopPrediction sampled(double gain, double period, int delay) {
  HomingScenario s = homing(gain * Eigen::MatrixXd::Identity(2, 2));
  s.control = {period, delay};
  return *prepare_homing(s).prediction.sampled;
}

// x_{k+1} = x_k - a x_{k-d} is Schur stable iff 0 < a < 2 sin(pi / (2 (2 d + 1))).
double delayed_bound(int d) { return 2.0 * std::sin(kPi / (2.0 * (2.0 * d + 1.0))); }

// RK4 on the negative real axis: |R(-x)| < 1 iff x < x*, by bisection on the polynomial itself.
double rk4_real_bound() {
  const auto R = [](double z) { return 1 + z + z * z / 2 + z * z * z / 6 + z * z * z * z / 24; };
  double lo = 2.0, hi = 3.0;  // R(-2) = 1/3, R(-3) = 11/8: |R| crosses 1 once between them
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (std::abs(R(-mid)) < 1.0 ? lo : hi) = mid;
  }
  return lo;
}

Eigen::MatrixXd random_shape(Rng& rng, int n, int m) {
  Eigen::MatrixXd X(n, m);
  for (Eigen::Index k = 0; k < X.size(); ++k) X(k) = rng.uniform(-10, 10);
  return X;
}

// The multiset distance between two spectra (each expected eigenvalue to its nearest unused one).
double spectrum_mismatch(std::vector<std::complex<double>> a, std::vector<std::complex<double>> b) {
  if (a.size() != b.size()) return 1e300;
  std::vector<bool> used(b.size(), false);
  double worst = 0.0;
  for (const auto& z : a) {
    std::size_t best = b.size();
    for (std::size_t i = 0; i < b.size(); ++i)
      if (!used[i] && (best == b.size() || std::abs(b[i] - z) < std::abs(b[best] - z))) best = i;
    used[best] = true;
    worst = std::max(worst, std::abs(b[best] - z));
  }
  return worst;
}

}  // namespace

// ---- item 3: tolerances ----

// The documented tolerance: a simple eigenvalue with |Re| <= 1e-9 max(1, ‖J‖_F) is on the axis.
// 5e-9 is outside it, 5e-10 inside, on both sides of 0 and at scale 1 and 1e4.
TEST(Tolerance, SimpleEigenvalueIsJudgedAtOneInAThousandMillionOfTheMatrixScale) {
  for (double scale : {1.0, 1e4}) {
    const StabilityClassification c = classify_stability(scale * diag({5e-9, -1}));
    EXPECT_NEAR(c.tolerance, 1e-9 * std::max(1.0, scale * std::hypot(5e-9, 1.0)), 1e-24 * scale) << scale;
    EXPECT_NEAR(c.cluster_tolerance, 10.0 * std::sqrt(2.220446049250313e-16) * c.scale, 1e-20 * scale);
    EXPECT_EQ(c.verdict, Verdict::unstable) << scale;
    EXPECT_EQ(classify_stability(scale * diag({5e-10, -1})).verdict, Verdict::marginal) << scale;
    EXPECT_EQ(classify_stability(scale * diag({-5e-10, -1})).verdict, Verdict::marginal) << scale;
    EXPECT_EQ(classify_stability(scale * diag({-5e-9, -1})).verdict, Verdict::stable) << scale;
  }
}

// A repeated but non-defective eigenvalue (C = alpha I) is judged like a simple one: 1e-8 off
// the axis is not rounding. Before, any two equal eigenvalues got the sqrt(eps) band.
TEST(Tolerance, RepeatedNonDefectiveEigenvalueGetsTheSimpleTolerance) {
  for (double scale : {1.0, 1e4}) {
    EXPECT_EQ(classify_stability(scale * diag({1e-8, 1e-8, -1})).verdict, Verdict::unstable) << scale;
    EXPECT_EQ(classify_stability(scale * diag({-1e-8, -1e-8, -1})).verdict, Verdict::stable) << scale;
    EXPECT_EQ(classify_stability(scale * diag({5e-10, 5e-10, -1})).verdict, Verdict::marginal) << scale;
    // The same with a random similarity (eigenvectors not orthogonal).
    Rng rng(2601);
    Eigen::MatrixXd V = Eigen::MatrixXd::Identity(3, 3);
    for (Eigen::Index k = 0; k < 9; ++k) V(k) += 0.3 * rng.uniform(-1, 1);
    EXPECT_EQ(classify_stability(scale * V * diag({1e-8, 1e-8, -1}) * V.inverse()).verdict,
              Verdict::unstable);
    EXPECT_EQ(classify_stability(scale * V * diag({-1e-8, -1e-8, -1}) * V.inverse()).verdict,
              Verdict::stable);
  }
}

// Only a defective cluster gets the 10 sqrt(eps) band: a 2 x 2 Jordan block at 1e-8 is on the
// axis (polynomial growth), at 1e-6 (beyond 10 sqrt(eps) = 1.5e-7) unstable.
TEST(Tolerance, OnlyADefectiveClusterGetsTheWideBand) {
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(3, 3);
  J(0, 1) = 1.0;
  J(2, 2) = -1.0;
  for (double re : {1e-8, -1e-8}) {
    J(0, 0) = J(1, 1) = re;
    const StabilityClassification c = classify_stability(J);
    EXPECT_EQ(c.verdict, Verdict::marginal) << re;
    EXPECT_TRUE(c.polynomial_growth) << re;
  }
  J(0, 0) = J(1, 1) = 1e-6;
  EXPECT_EQ(classify_stability(J).verdict, Verdict::unstable);
  J(0, 0) = J(1, 1) = -1e-6;
  EXPECT_EQ(classify_stability(J).verdict, Verdict::stable);
}

// The continuous case: a double integrator with damping 1e-7 under C = -I has
// s² + 1e-7 s + 1 = 0 twice, Re s = -5e-8: stable, as with C = diag(-1, -1.1).
TEST(Tolerance, LightlyDampedDoubleIntegratorIsStableWithARepeatedGain) {
  const DoubleIntegratorBody model{.damping = 1e-7 * Eigen::MatrixXd::Identity(2, 2)};
  for (const Eigen::MatrixXd& C : {Eigen::MatrixXd(-Eigen::MatrixXd::Identity(2, 2)), diag({-1, -1.1})}) {
    HomingScenario s = homing(C);
    s.model = model;
    const PreparedHoming p = prepare_homing(s);
    EXPECT_EQ(p.prediction.verdict, Verdict::stable);
    EXPECT_NEAR(p.prediction.stability.largest_real_part, -5e-8, 1e-14);
  }
  // Damping -1e-7: the mirror image, unstable.
  HomingScenario s = homing(-Eigen::MatrixXd::Identity(2, 2));
  s.model = DoubleIntegratorBody{.damping = -model.damping};
  EXPECT_EQ(prepare_homing(s).prediction.verdict, Verdict::unstable);
}

// Sampled: gain -5, delay 1, period 0.2000001 has spectral radius 1.00000025 (z² - z + T 5 = 0,
// |z|² = 5 T): unstable; 0.1999999 stable.
TEST(Tolerance, SampledLoopJustOutsideTheCircleIsUnstable) {
  const SampledLoopPrediction out = sampled(-5, 0.2000001, 1);
  EXPECT_NEAR(out.spectral_radius, std::sqrt(5 * 0.2000001), 1e-12);
  EXPECT_EQ(out.verdict, Verdict::unstable);
  EXPECT_EQ(sampled(-5, 0.1999999, 1).verdict, Verdict::stable);
}

// The largest stable period at gain -5 for d = 0..3: 2 sin(pi / (2 (2d + 1))) / 5 = 0.4, 0.2,
// 0.1236067977, 0.08900837, within 1e-8 relative; periods 1e-7 relative either side of it are
// stable and unstable.
TEST(Tolerance, LargestStablePeriodMatchesTheDelayedRecursionBoundToOneInAHundredMillion) {
  const double expected[] = {0.4, 0.2, 0.1236067977499790, 0.0890083735825258};
  for (int d = 0; d <= 3; ++d) {
    const double bound = delayed_bound(d) / 5.0;
    EXPECT_NEAR(bound, expected[d], 1e-15);
    const SampledLoopPrediction p = sampled(-5, 0.01, d);
    ASSERT_TRUE(p.margins_computed);
    EXPECT_NEAR(p.largest_stable_period / bound, 1.0, 1e-8)
        << "d " << d << " got " << p.largest_stable_period;
    EXPECT_EQ(sampled(-5, bound * (1 - 1e-7), d).verdict, Verdict::stable) << d;
    EXPECT_EQ(sampled(-5, bound * (1 + 1e-7), d).verdict, Verdict::unstable) << d;
  }
}

// The largest stable delay at a period just below / above the d = 2 bound.
TEST(Tolerance, LargestStableDelayFlipsAtTheBound) {
  const double bound2 = delayed_bound(2) / 5.0;
  EXPECT_EQ(sampled(-5, bound2 * (1 - 1e-7), 0).largest_stable_delay, 2);
  EXPECT_EQ(sampled(-5, bound2 * (1 + 1e-7), 0).largest_stable_delay, 1);
}

// The integrator's largest stable dt: Euler 2 |Re λ| / |λ|², RK4 x* / |λ| on the real axis and
// 2 sqrt(2) / |λ| on the imaginary axis (|R(iy)|² = 1 - y⁶/72 + y⁸/576), within 1e-8; dt 1e-7
// relative either side is stable / unstable.
TEST(Tolerance, LargestStableDtMatchesTheClosedForms) {
  const PreparedHoming real = prepare_homing(homing(-5 * Eigen::MatrixXd::Identity(2, 2)));
  const PreparedHoming axis = prepare_homing(homing(-5 * Eigen::MatrixXd::Identity(2, 2), 90.0));
  ASSERT_EQ(axis.prediction.verdict, Verdict::marginal);
  const double x_star = rk4_real_bound();
  EXPECT_NEAR(x_star, 2.785293563405282, 1e-12);
  struct Case {
    const PreparedHoming* p;
    Integrator integrator;
    double bound;
  };
  for (const Case& c : {Case{&real, Integrator::euler, 0.4}, Case{&real, Integrator::rk4, x_star / 5},
                        Case{&axis, Integrator::rk4, 2 * std::sqrt(2.0) / 5}}) {
    const IntegratorCheck check = check_integrator(c.p->prediction.stability, c.integrator, 0.01);
    EXPECT_NEAR(check.largest_stable_dt / c.bound, 1.0, 1e-8) << to_string(c.integrator);
    EXPECT_TRUE(check_integrator(c.p->prediction.stability, c.integrator, c.bound * (1 - 1e-7)).stable);
    EXPECT_EQ(check_integrator(c.p->prediction.stability, c.integrator, c.bound * (1 + 1e-7)).verdict,
              Verdict::unstable);
  }
}

// ---- item 6: what the integrator does ----

// Euler on a marginal loop (90° anchor rotation, gain -5): |1 + 0.05 i| = sqrt(1.0025) > 1 at
// every dt, so the discretised loop is unstable while the continuous one is marginal, and the
// warning says no Euler dt is stable and gives RK4's 2 sqrt(2) / 5.
TEST(IntegratorVerdict, EulerOnAMarginalLoopIsUnstableAndSaysSo) {
  HomingScenario s = homing(-5 * Eigen::MatrixXd::Identity(2, 2), 90.0);
  const PreparedHoming p = prepare_homing(s);
  SimulationOptions o;
  o.integrator = Integrator::euler;
  o.dt = 0.01;
  const IntegratorCheck check = check_integrator(p.prediction.stability, o.integrator, o.dt);
  EXPECT_EQ(check.verdict, Verdict::unstable);
  EXPECT_NEAR(check.worst_amplification, std::sqrt(1.0025), 1e-15);
  EXPECT_EQ(check.largest_stable_dt, 0.0);
  const auto warnings = scenario::homing_warnings(p, o);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("makes the marginal linearised loop unstable"), std::string::npos)
      << warnings[0];
  EXPECT_NE(warnings[0].find("no dt is stable with euler"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("rk4 is stable for dt below 0.565685"), std::string::npos) << warnings[0];
  const nlohmann::json j = scenario::prediction_json(p.prediction, p.agents, o);
  EXPECT_EQ(j["integrator_verdict"], "unstable");
  EXPECT_EQ(j["verdict"], "marginal");
  // RK4 damps the axis slightly at this dt: its discretised loop converges, no warning.
  o.integrator = Integrator::rk4;
  EXPECT_EQ(check_integrator(p.prediction.stability, o.integrator, o.dt).verdict, Verdict::stable);
  EXPECT_TRUE(scenario::homing_warnings(p, o).empty());
}

// An overdamped double integrator (damping 1e4, gain -5): s² + 1e4 s + 5 = 0 has a fast root
// s₂ = -(1e4 + sqrt(1e8 - 20)) / 2; Euler at dt 0.01 amplifies it by |1 + 0.01 s₂| ≈ 99, and
// the largest stable dt is 2 / |s₂|.
TEST(IntegratorVerdict, OverdampedDoubleIntegratorUnderEulerWarnsWithTheLargestStableDt) {
  HomingScenario s = homing(-5 * Eigen::MatrixXd::Identity(2, 2));
  s.model = DoubleIntegratorBody{.damping = 1e4 * Eigen::MatrixXd::Identity(2, 2)};
  const PreparedHoming p = prepare_homing(s);
  ASSERT_NE(p.prediction.verdict, Verdict::unstable);
  SimulationOptions o;
  o.integrator = Integrator::euler;
  o.dt = 0.01;
  const double fast = (1e4 + std::sqrt(1e8 - 20)) / 2;
  const IntegratorCheck check = check_integrator(p.prediction.stability, o.integrator, o.dt);
  EXPECT_EQ(check.verdict, Verdict::unstable);
  EXPECT_NEAR(check.worst_amplification, 0.01 * fast - 1, 1e-9);
  EXPECT_NEAR(check.largest_stable_dt * fast / 2, 1.0, 1e-12);
  const auto warnings = scenario::homing_warnings(p, o);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("the largest stable dt is 0.0002"), std::string::npos) << warnings[0];
}

// dt = 1e-17: 1 + dt λ rounds to 1, but |R|² - 1 = 2 dt Re λ + dt² |λ|² < 0 exactly: stable, no warning.
TEST(IntegratorVerdict, ATinyStepIsStableNotUnstable) {
  const PreparedHoming p = prepare_homing(homing(-5 * Eigen::MatrixXd::Identity(2, 2)));
  for (Integrator integrator : {Integrator::euler, Integrator::rk4}) {
    SimulationOptions o;
    o.integrator = integrator;
    o.dt = 1e-17;
    const IntegratorCheck check = check_integrator(p.prediction.stability, integrator, o.dt);
    EXPECT_TRUE(check.stable) << to_string(integrator);
    EXPECT_EQ(check.verdict, Verdict::stable) << to_string(integrator);
    EXPECT_LT(check.worst_excess, 0.0);
    EXPECT_NEAR(check.worst_excess, -2 * 5e-17, 1e-30);
    EXPECT_TRUE(scenario::homing_warnings(p, o).empty()) << to_string(integrator);
  }
}

// control.delay 300 is computed (z^300 (z - 1) = -5 T, stable below T = 2 sin(pi / 1202) / 5);
// past the lifted-size limit the verdict is unknown and the note gives the limit.
TEST(IntegratorVerdict, LongDelaysAreComputedOrUnknownWithTheLimit) {
  const double bound = delayed_bound(300) / 5;
  EXPECT_EQ(sampled(-5, 0.9 * bound, 300).verdict, Verdict::stable);
  EXPECT_EQ(sampled(-5, 1.1 * bound, 300).verdict, Verdict::unstable);
  const SampledLoopPrediction far = sampled(-5, 1e-4, kMaxLiftedSize);
  EXPECT_EQ(far.verdict, Verdict::unknown);
  EXPECT_TRUE(std::isnan(far.spectral_radius));
  EXPECT_NE(far.note.find("above the limit of " + std::to_string(kMaxLiftedSize)), std::string::npos)
      << far.note;
  const auto w = scenario::sampled_warnings(far);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("verdict is unknown"), std::string::npos) << w[0];
}

// ---- item 4: unknown only where nothing was computed ----

TEST(Unknown, AGradientGroupBeyondTheDenseLimitIsUnknownWithItsReason) {
  FormationScenario s;
  s.formation.resize(2, 201);
  Rng rng(2604);
  s.formation = random_shape(rng, 2, 201);
  s.law = GradientParameters{0.001, {}};
  const FormationProblem problem = prepare_formation(s);
  EXPECT_FALSE(linearization_affordable(problem.controller));
  SweepPoint point;
  EXPECT_EQ(formation_sweep_prediction(problem, s, point, false), Verdict::unknown);
  const nlohmann::json j = scenario::unknown_formation_prediction_json(problem);
  EXPECT_EQ(j["verdict"], "unknown");
  EXPECT_EQ(j["stable"], false);
  EXPECT_NE(j["reason"].get<std::string>().find("n m <= 400"), std::string::npos);
  EXPECT_NE(j["reason"].get<std::string>().find("402"), std::string::npos);
  // roa.csv spells it.
  std::vector<SweepCell> cells(1);
  cells[0].prediction = Verdict::unknown;
  EXPECT_NE(io::roa_csv(cells, false, false).find(",0,unknown\n"), std::string::npos);
}

// 400 distance-coupled agents (n m = 800, beyond the dense limit) are now computed: C = -250 I
// gives eigenvalues -250 and -500 (docs/theory.md §4.3), so Euler at dt 0.01 is unstable and
// the largest stable dt is 2 / 500, where before `sweep` said stable and `run` warned nothing.
TEST(Unknown, LargeDistanceCoupledGroupIsComputedWithItsIntegratorCheck) {
  FormationScenario s;
  Rng rng(2605);
  s.formation = random_shape(rng, 2, 400);
  s.law = DistanceCoupledParameters{-250 * Eigen::MatrixXd::Identity(2, 2), PairSet::all_pairs()};
  const FormationProblem problem = prepare_formation(s);
  SimulationOptions o;
  o.dt = 0.01;
  o.integrator = Integrator::euler;
  const auto prediction =
      predict_formation(problem.controller, std::nullopt, o.integrator, o.dt, problem.model);
  ASSERT_TRUE(prediction.has_value());
  EXPECT_TRUE(prediction->at_target.reduced);
  EXPECT_EQ(prediction->at_target.verdict, Verdict::stable);
  EXPECT_NEAR(prediction->at_target.largest_transverse_real_part, -250, 1e-9);
  EXPECT_EQ(prediction->integrator.verdict, Verdict::unstable);
  EXPECT_NEAR(prediction->integrator.largest_stable_dt, 2.0 / 500, 1e-13);
  const auto warnings = scenario::formation_warnings(problem, prediction, o);
  ASSERT_FALSE(warnings.empty());
  const std::string key = "the largest stable dt is ";
  const auto at = warnings.back().find(key);
  ASSERT_NE(at, std::string::npos) << warnings.back();
  EXPECT_NEAR(std::stod(warnings.back().substr(at + key.size())), 2.0 / 500, 1e-13) << warnings.back();
}

// ---- item 5: the reduced linearisation against the dense one ----

// J v from the factors equals the dense Jacobian's product, and ‖J‖_F its norm.
TEST(Reduced, FactoredProductAndNormMatchTheDenseJacobian) {
  for (int trial = 0; trial < 6; ++trial) {
    Rng rng(2606, {static_cast<std::uint64_t>(trial)});
    const int n = trial % 2 ? 3 : 2, m = 9 + trial;
    const Eigen::MatrixXd X = random_shape(rng, n, m);
    Eigen::MatrixXd C = -3 * Eigen::MatrixXd::Identity(n, n);
    for (Eigen::Index k = 0; k < C.size(); ++k) C(k) += rng.uniform(-1, 1);
    const DistanceCoupledFormation law(X, C);
    const Eigen::MatrixXd at = random_shape(rng, n, m);
    const Eigen::MatrixXd J = law.jacobian(at);
    const auto f = law.jacobian_factors(at);
    const Eigen::MatrixXd v = random_shape(rng, n, m);
    const Eigen::MatrixXd Jv = f.apply(v);
    const Eigen::VectorXd dense = J * Eigen::Map<const Eigen::VectorXd>(v.data(), v.size());
    EXPECT_LT((Eigen::Map<const Eigen::VectorXd>(Jv.data(), Jv.size()) - dense).norm(),
              1e-10 * J.norm() * v.norm());
    EXPECT_NEAR(f.frobenius_norm() / J.norm(), 1.0, 1e-12);
  }
}

// Random shapes, gains, rotated and perturbed linearisation points, both bodies, 2-D and 3-D:
// the reduced spectrum is the dense one (to 1e-8 of the scale), with the same verdict,
// rightmost eigenvalue, integrator check and sampled verdict.
TEST(Reduced, SpectrumVerdictIntegratorAndSampledMatchTheDenseSolve) {
  for (int trial = 0; trial < 12; ++trial) {
    Rng rng(2607, {static_cast<std::uint64_t>(trial)});
    const int n = trial % 3 == 2 ? 3 : 2, m = 12 + 3 * trial;
    const Eigen::MatrixXd X = random_shape(rng, n, m);
    Eigen::MatrixXd C = -2 * Eigen::MatrixXd::Identity(n, n);
    if (trial % 2)
      for (Eigen::Index k = 0; k < C.size(); ++k) C(k) += rng.uniform(-0.5, 0.5);
    const DistanceCoupledFormation law(X, C);
    Eigen::MatrixXd at = X;
    if (trial % 4 >= 2) {
      const double deg = rng.uniform(-60, 60);
      const Eigen::MatrixXd R = n == 2 ? Eigen::MatrixXd(rotation_2d(deg))
                                       : Eigen::MatrixXd(rotation_3d(Eigen::Vector3d::UnitZ(), deg));
      at = R * X;
    }
    AgentModel model;
    if (trial % 3 == 1) {
      Eigen::MatrixXd damping = (trial % 2 ? 1.5 : 2.0) * Eigen::MatrixXd::Identity(n, n);
      if (trial % 2) damping(0, n - 1) = 0.3;  // a general D: the whole lift
      model = DoubleIntegratorBody{.damping = damping};
    }
    const FormationLinearization dense = linearize_formation(FormationLawVariant(law), at, model);
    const FormationLinearization reduced = linearize_reduced(law, at, model);
    ASSERT_FALSE(dense.reduced);
    ASSERT_TRUE(reduced.reduced);
    const double scale = dense.stability.scale;
    EXPECT_NEAR(reduced.stability.scale / scale, 1.0, 1e-12) << trial;
    EXPECT_LT(spectrum_mismatch(dense.stability.eigenvalues, reduced.stability.eigenvalues), 1e-8 * scale)
        << "trial " << trial;
    EXPECT_EQ(dense.verdict, reduced.verdict) << trial;
    EXPECT_NEAR(dense.largest_transverse_real_part, reduced.largest_transverse_real_part, 1e-8 * scale)
        << trial;
    EXPECT_EQ(reduced.eigenvalue_count, dense.eigenvalues.size());
    EXPECT_EQ(reduced.eigenvalues.size(), kListedEigenvalues);
    EXPECT_NEAR(reduced.eigenvalues.front().real(), dense.largest_transverse_real_part, 1e-8 * scale);
    for (Integrator integrator : {Integrator::euler, Integrator::rk4}) {
      const IntegratorCheck a = check_integrator(dense.stability, integrator, 0.05);
      const IntegratorCheck b = check_integrator(reduced.stability, integrator, 0.05);
      EXPECT_EQ(a.verdict, b.verdict) << trial;
      EXPECT_NEAR(a.largest_stable_dt, b.largest_stable_dt, 1e-8 * a.largest_stable_dt) << trial;
    }
    const SampledLoopPrediction sa = sampled_loop(dense, model).evaluate(0.05, 1);
    const SampledLoopPrediction sb = sampled_loop(reduced, model).evaluate(0.05, 1);
    EXPECT_EQ(sa.verdict, sb.verdict) << trial;
    EXPECT_NEAR(sa.spectral_radius, sb.spectral_radius, 1e-9) << trial;
  }
}

// The closed form at X_eq with C = alpha I (docs/theory.md §4.3): 2 alpha n(n+1)/2 times,
// alpha n(m - n - 1) times, at a size no dense solve reaches.
TEST(Reduced, LargeGroupAtTheTargetHasTheClosedFormSpectrum) {
  Rng rng(2608);
  const int n = 2, m = 5000;
  const double alpha = -3;
  const DistanceCoupledFormation law(random_shape(rng, n, m), alpha);
  const FormationLinearization lin = linearize_formation(FormationLawVariant(law));
  ASSERT_TRUE(lin.reduced);
  EXPECT_EQ(lin.verdict, Verdict::stable);
  EXPECT_EQ(lin.eigenvalue_count, static_cast<std::size_t>(n * m));
  int at_alpha = 0, at_two_alpha = 0, at_zero = 0;
  for (const auto& z : lin.stability.eigenvalues) {
    at_alpha += std::abs(z - alpha) < 1e-9;
    at_two_alpha += std::abs(z - 2 * alpha) < 1e-9;
    at_zero += std::abs(z) < 1e-9;
  }
  EXPECT_EQ(at_alpha, n * (m - n - 1));
  EXPECT_EQ(at_two_alpha, n * (n + 1) / 2);
  EXPECT_EQ(at_zero, n * (n + 1) / 2);
  EXPECT_NEAR(lin.largest_transverse_real_part, alpha, 1e-9);
}
