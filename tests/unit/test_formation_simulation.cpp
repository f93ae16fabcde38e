// Formation simulator: translated copies move in parallel (fig:multi_offset), small
// perturbations converge under both laws, status rules, documented noise streams, start
// generation.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "dcoupling/geometry/kabsch.hpp"
#include "dcoupling/geometry/transform.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/formation_simulation.hpp"
#include "eigen_testing.hpp"
#include "formation_law_fixtures.hpp"

using namespace dcoupling;
using dcoupling::testing::random_matrix;

namespace {

struct Sample {
  double t;
  Eigen::MatrixXd positions;
  Eigen::MatrixXd estimates;  // empty under the gradient law
  double W;
};

class Recorder : public FormationObserver {
 public:
  void on_sample(double t, const Eigen::MatrixXd& positions, const Eigen::MatrixXd* estimates,
                 double W) override {
    samples.push_back({t, positions, estimates ? *estimates : Eigen::MatrixXd(), W});
  }
  std::vector<Sample> samples;
};

Eigen::MatrixXd square() { return (Eigen::MatrixXd(2, 4) << 0, 10, 10, 0, 0, 0, 10, 10).finished(); }

Eigen::MatrixXd tetrahedron_plus() {
  return (Eigen::MatrixXd(3, 5) << 0, 10, 0, 0, 5, 0, 0, 10, 0, 5, 0, 0, 0, 10, 5).finished();
}

FormationScenario scenario_of(const Eigen::MatrixXd& Xeq, std::string_view law, double eps) {
  FormationScenario s;
  s.formation = Xeq;
  s.law = dcoupling::testing::law_named(law, -5.0 * Eigen::MatrixXd::Identity(Xeq.rows(), Xeq.rows()), 0.01);
  s.start.perturbation = eps;
  return s;
}

SimulationOptions options(double duration, double converged_below = 1e-6) {
  SimulationOptions o;
  o.dt = 0.01;
  o.duration = duration;
  o.converged_below = converged_below;
  o.diverged_above = 1e6;
  return o;
}

double max_pair_distance_error(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Xeq) {
  double worst = 0.0;
  for (Eigen::Index i = 0; i < X.cols(); ++i)
    for (Eigen::Index j = i + 1; j < X.cols(); ++j)
      worst = std::max(worst, std::abs((X.col(i) - X.col(j)).norm() - (Xeq.col(i) - Xeq.col(j)).norm()));
  return worst;
}

}  // namespace

TEST(FormationSimulation, TranslatedCopiesFollowTrajectoriesOffsetByExactlyR) {
  for (const Eigen::MatrixXd& Xeq : {square(), tetrahedron_plus()}) {
    for (const std::string_view law : dcoupling::testing::kBothLaws) {
      for (Integrator integrator : {Integrator::euler, Integrator::rk4}) {
        const FormationScenario s = scenario_of(Xeq, law, 5.0);
        const FormationProblem problem = prepare_formation(s);
        const Eigen::MatrixXd X1 = formation_start(s, 5);
        const Eigen::VectorXd r = Eigen::VectorXd::LinSpaced(Xeq.rows(), 30.0, -20.0);
        const Eigen::MatrixXd X2 = X1.colwise() + r;
        SimulationOptions o = options(5.0, 0.0);
        o.integrator = integrator;
        Recorder a, b;
        const FormationResult ra = simulate_formation(problem, X1, o, 1, &a);
        const FormationResult rb = simulate_formation(problem, X2, o, 1, &b);
        ASSERT_EQ(a.samples.size(), b.samples.size());
        ASSERT_GT(a.samples.size(), 400u) << to_string(ra.status) << " W=" << ra.final_W << "\n"
                                          << ra.final_positions;
        for (std::size_t i = 0; i < a.samples.size(); ++i) {
          ASSERT_EIGEN_NEAR(Eigen::MatrixXd(b.samples[i].positions.colwise() - r), a.samples[i].positions,
                            1e-9)
              << law << " " << to_string(integrator) << " sample " << i;
          // The anchor-frame estimates are the same for both groups (Proposition 4).
          ASSERT_EIGEN_NEAR(b.samples[i].estimates, a.samples[i].estimates, 1e-9);
          ASSERT_NEAR(b.samples[i].W, a.samples[i].W, 1e-9);
        }
        EXPECT_EIGEN_NEAR(Eigen::MatrixXd(rb.final_positions.colwise() - r), ra.final_positions, 1e-9);
        // The motion is real, not a standstill.
        EXPECT_GT((ra.final_positions - X1).norm(), 1.0);
      }
    }
  }
}

TEST(FormationSimulation, DistanceCoupledConvergesFromSmallPerturbations) {
  for (const Eigen::MatrixXd& Xeq : {square(), tetrahedron_plus()}) {
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      const FormationScenario s = scenario_of(Xeq, DistanceCoupledFormation::name, 0.1);
      const Eigen::MatrixXd X0 = formation_start(s, seed);
      const FormationResult r = simulate_formation(prepare_formation(s), X0, options(20.0), seed);
      EXPECT_EQ(r.status, RunStatus::converged) << "seed " << seed << " W = " << r.final_W;
      EXPECT_LT(r.final_W, 1e-6);
      EXPECT_GT(r.initial_W, 1e-2);
      EXPECT_LT(max_pair_distance_error(r.final_positions, Xeq), 1e-6);
      EXPECT_NEAR(r.alignment.rotation.determinant(), 1.0, 1e-12);
      EXPECT_EIGEN_NEAR(r.aligned, Xeq, 1e-6);
    }
  }
}

TEST(FormationSimulation, GradientLawConvergesToTheTargetDistances) {
  for (const Eigen::MatrixXd& Xeq : {square(), tetrahedron_plus()}) {
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      const FormationScenario s = scenario_of(Xeq, GradientFormation::name, 0.5);
      const Eigen::MatrixXd X0 = formation_start(s, seed);
      const FormationResult r = simulate_formation(prepare_formation(s), X0, options(60.0, 1e-8), seed);
      EXPECT_EQ(r.status, RunStatus::converged) << "seed " << seed << " W = " << r.final_W;
      EXPECT_LT(max_pair_distance_error(r.final_positions, Xeq), 1e-8);
      // Internal forces only: the centroid stays where it started.
      EXPECT_EIGEN_NEAR(Eigen::VectorXd(r.final_positions.rowwise().mean()),
                        Eigen::VectorXd(X0.rowwise().mean()), 1e-9);
    }
  }
}

TEST(FormationSimulation, ExactFastPathAndMeasuredPathGiveTheSameRun) {
  const FormationScenario s = scenario_of(tetrahedron_plus(), DistanceCoupledFormation::name, 3.0);
  FormationProblem fast = prepare_formation(s), measured = prepare_formation(s);
  measured.noise = dcoupling::testing::exact_ranges_measured_per_agent();
  const Eigen::MatrixXd X0 = formation_start(s, 3);
  Recorder a, b;
  SimulationOptions o = options(3.0, 0.0);
  o.integrator = Integrator::rk4;
  simulate_formation(fast, X0, o, 3, &a);
  simulate_formation(measured, X0, o, 3, &b);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t i = 0; i < a.samples.size(); ++i) {
    ASSERT_EIGEN_NEAR(a.samples[i].positions, b.samples[i].positions, 1e-10) << "sample " << i;
    ASSERT_EIGEN_NEAR(a.samples[i].estimates, b.samples[i].estimates, 1e-10) << "sample " << i;
  }
}

TEST(FormationSimulation, BothLawsDrawTheDocumentedNoiseStreams) {
  // One Euler step by hand from Rng(seed, {kFormationNoiseStream, k}): each agent draws one
  // error per other agent, in index order, whatever the law.
  const std::uint64_t seed = 77;
  const NoiseModel noise = NoiseModel::uniform(0.5);
  for (const std::string_view law : dcoupling::testing::kBothLaws) {
    FormationScenario s = scenario_of(square(), law, 2.0);
    s.noise = noise;
    const FormationProblem problem = prepare_formation(s);
    const Eigen::MatrixXd X0 = formation_start(s, seed);
    SimulationOptions o = options(0.02, 0.0);
    Recorder rec;
    simulate_formation(problem, X0, o, seed, &rec);
    ASSERT_GE(rec.samples.size(), 2u);

    Eigen::MatrixXd U(2, 4), estimates(2, 4);
    Eigen::VectorXd d(4);
    for (int k = 0; k < 4; ++k) {
      Rng rng(seed, {kFormationNoiseStream, static_cast<std::uint64_t>(k)});
      measure_agent_distances(X0, k, noise, rng, d);
      if (law == DistanceCoupledFormation::name) {
        std::get<DistanceCoupledFormation>(problem.controller).estimate_agent(d, estimates.col(k));
      } else {
        std::get<GradientFormation>(problem.controller).agent_command(X0, k, d, U.col(k));
      }
    }
    if (law == DistanceCoupledFormation::name) {
      std::get<DistanceCoupledFormation>(problem.controller).command(estimates, U);
      EXPECT_EIGEN_NEAR(rec.samples[0].estimates, estimates, 1e-14);
    }
    EXPECT_EIGEN_NEAR(rec.samples[1].positions, Eigen::MatrixXd(X0 + 0.01 * U), 1e-13) << law;
  }
}

TEST(FormationSimulation, RunsAreDeterministicForASeed) {
  FormationScenario s = scenario_of(square(), DistanceCoupledFormation::name, 5.0);
  s.noise = NoiseModel::gaussian(0.3);
  const FormationProblem problem = prepare_formation(s);
  const FormationResult a = simulate_formation(problem, formation_start(s, 4), options(2.0), 4);
  const FormationResult b = simulate_formation(problem, formation_start(s, 4), options(2.0), 4);
  const FormationResult c = simulate_formation(problem, formation_start(s, 4), options(2.0), 5);
  EXPECT_EQ(a.final_positions, b.final_positions);
  EXPECT_NE(a.final_positions, c.final_positions);
}

TEST(FormationSimulation, RecordsEveryKthStepAndTheFinalStateWithTheirW) {
  const FormationScenario s = scenario_of(square(), DistanceCoupledFormation::name, 5.0);
  SimulationOptions o = options(1.0, 0.0);
  o.record_every = 30;
  Recorder rec;
  const FormationResult r = simulate_formation(prepare_formation(s), formation_start(s, 1), o, 1, &rec);
  EXPECT_EQ(r.status, RunStatus::max_time);
  EXPECT_EQ(r.steps, 100);
  ASSERT_EQ(rec.samples.size(), 5u);  // t = 0, 0.3, 0.6, 0.9 and the final 1.0
  EXPECT_NEAR(rec.samples.back().t, 1.0, 1e-12);
  EXPECT_EQ(rec.samples.back().positions, r.final_positions);
  for (const Sample& sample : rec.samples)
    EXPECT_NEAR(sample.W, formation_error(sample.positions, s.formation), 1e-12);
  EXPECT_NEAR(r.final_W, rec.samples.back().W, 0.0);
  EXPECT_NEAR(r.initial_W, rec.samples.front().W, 0.0);
}

TEST(FormationSimulation, StartingInFormationConvergesAtStepZero) {
  const FormationScenario s = scenario_of(square(), DistanceCoupledFormation::name, 0.0);
  Recorder rec;
  const Eigen::MatrixXd X0 = (rotation_2d(40) * square()).colwise() + Eigen::Vector2d(3, 4);
  const FormationResult r = simulate_formation(prepare_formation(s), X0, options(1.0), 1, &rec);
  EXPECT_EQ(r.status, RunStatus::converged);
  EXPECT_EQ(r.steps, 0);
  EXPECT_EQ(rec.samples.size(), 1u);
}

TEST(FormationSimulation, UnstableGainDivergesAndStopsAtTheThreshold) {
  FormationScenario s = scenario_of(square(), DistanceCoupledFormation::name, 1.0);
  dcoupling::testing::distance_coupled(s.law).gain = 5.0 * Eigen::MatrixXd::Identity(2, 2);  // the wrong sign
  Recorder rec;
  const FormationResult r =
      simulate_formation(prepare_formation(s), formation_start(s, 1), options(100.0), 1, &rec);
  EXPECT_EQ(r.status, RunStatus::diverged);
  EXPECT_GT(r.final_positions.cwiseAbs().maxCoeff(), 1e6);
  EXPECT_TRUE(r.final_positions.allFinite());
  EXPECT_LT(r.time, 100.0);
  for (const Sample& sample : rec.samples)
    EXPECT_TRUE(sample.positions.allFinite() && std::isfinite(sample.W));
}

TEST(FormationSimulation, NonFiniteStateStopsAtTheLastFiniteOne) {
  FormationScenario s = scenario_of(square(), DistanceCoupledFormation::name, 1.0);
  dcoupling::testing::distance_coupled(s.law).gain = 1e300 * Eigen::MatrixXd::Identity(2, 2);
  SimulationOptions o = options(1.0);
  o.diverged_above = 1e308;
  Recorder rec;
  const FormationResult r = simulate_formation(prepare_formation(s), formation_start(s, 1), o, 1, &rec);
  EXPECT_EQ(r.status, RunStatus::diverged);
  EXPECT_TRUE(r.final_positions.allFinite());
  for (const Sample& sample : rec.samples)
    EXPECT_TRUE(sample.positions.allFinite() && std::isfinite(sample.W));
  for (std::size_t i = 1; i < rec.samples.size(); ++i) EXPECT_GT(rec.samples[i].t, rec.samples[i - 1].t);
}

TEST(FormationSimulation, StartIsThePerturbedRotatedTranslatedTarget) {
  FormationScenario s = scenario_of(square(), DistanceCoupledFormation::name, 0.5);
  s.start.rotation = rotation_2d(30);
  s.start.translation = Eigen::Vector2d(100, -50);
  const Eigen::MatrixXd X0 = formation_start(s, 9);
  const Eigen::MatrixXd omega =
      s.start.rotation.transpose() * (X0.colwise() - s.start.translation) - s.formation;
  EXPECT_LE(omega.cwiseAbs().maxCoeff(), 0.5);
  EXPECT_GT(omega.cwiseAbs().maxCoeff(), 0.1);
  EXPECT_EQ(formation_start(s, 9), X0);
  EXPECT_NE(formation_start(s, 10), X0);
  // The draws come from Rng(seed, {kFormationStartStream}), agent 0's coordinates first.
  Rng rng(9, {kFormationStartStream});
  EXPECT_NEAR(omega(0, 0), rng.uniform(-0.5, 0.5), 1e-12);
  EXPECT_NEAR(omega(1, 0), rng.uniform(-0.5, 0.5), 1e-12);
  // Both laws start from the same X(0).
  s.law = GradientParameters{0.01, {}};
  EXPECT_EQ(formation_start(s, 9), X0);

  s.start.positions = square();
  EXPECT_EQ(formation_start(s, 9), square());
  s.start.positions = Eigen::MatrixXd::Zero(2, 3);
  EXPECT_THROW(formation_start(s, 9), std::invalid_argument);
}

TEST(FormationSimulation, RefusesInconsistentInput) {
  const FormationScenario s = scenario_of(square(), DistanceCoupledFormation::name, 0.5);
  const FormationProblem problem = prepare_formation(s);
  EXPECT_THROW(simulate_formation(problem, Eigen::MatrixXd::Zero(2, 3), options(1.0), 1),
               std::invalid_argument);
  Eigen::MatrixXd nan = square();
  nan(0, 0) = std::nan("");
  EXPECT_THROW(simulate_formation(problem, nan, options(1.0), 1), std::invalid_argument);
  SimulationOptions bad = options(1.0);
  bad.dt = 0.0;
  EXPECT_THROW(simulate_formation(problem, square(), bad, 1), std::invalid_argument);
  FormationScenario thin = scenario_of(Eigen::MatrixXd::Random(3, 2), GradientFormation::name, 0.5);
  EXPECT_THROW(prepare_formation(thin), std::invalid_argument);
}

TEST(FormationSimulation, WithRangeNoiseBothLawsSettleInANeighbourhoodThatScalesWithTheNoise) {
  for (const std::string_view law : dcoupling::testing::kBothLaws) {
    for (double eps : {0.1, 1.0}) {
      for (std::uint64_t seed = 1; seed <= 5; ++seed) {
        FormationScenario s = scenario_of(square(), law, 1.0);
        s.noise = NoiseModel::uniform(eps);
        const FormationResult r =
            simulate_formation(prepare_formation(s), formation_start(s, seed), options(20.0, 1e-9), seed);
        EXPECT_EQ(r.status, RunStatus::max_time);
        EXPECT_LT(r.final_W, 0.6 * eps) << law << " eps=" << eps << " seed=" << seed;
        EXPECT_GT(r.final_W, 1e-3 * eps) << law << " eps=" << eps << " seed=" << seed;
      }
    }
  }
}
