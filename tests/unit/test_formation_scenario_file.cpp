// task: formation scenario files (docs/scenarios.md): every key read, both laws on the same
// start, located errors for the mistakes people make.
#include <gtest/gtest.h>

#include <string>

#include "dcoupling/geometry/transform.hpp"
#include "dcoupling/scenario/formation_output.hpp"
#include "dcoupling/scenario/scenario.hpp"
#include "eigen_testing.hpp"
#include "test_paths.hpp"

using namespace dcoupling;
using namespace dcoupling::io;
using namespace dcoupling::scenario;

namespace {

Scenario parse(const std::string& text) { return parse_scenario(load_yaml_text(text, "test.yaml")); }

std::string error_of(const std::string& text) {
  try {
    parse(text);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(accepted)";
}

const std::string kHead = "task: formation\nformation: [[0, 0], [10, 0], [10, 10], [0, 10]]\n";

}  // namespace

TEST(FormationScenarioFile, ReadsEveryKey) {
  const Scenario s = parse(kHead +
                           "start: {perturbation: 2.5, rotation: 30, translation: [1, 2]}\n"
                           "controller: {law: distance-coupled, gain: [[-5, 1], [0, -4]], pairs: reference}\n"
                           "noise: {model: gaussian, magnitude: 0.2}\n"
                           "seed: 12\n"
                           "simulation: {integrator: rk4, dt: 0.005, duration: 3, record_every: 4}\n");
  ASSERT_TRUE(s.is_formation());
  const FormationScenario& f = s.formation();
  EXPECT_EQ(f.agent_count(), 4);
  EXPECT_EQ(f.dimension(), 2);
  EXPECT_EQ(f.formation.col(2), Eigen::Vector2d(10, 10));
  ASSERT_TRUE(std::holds_alternative<DistanceCoupledParameters>(f.law));
  EXPECT_EQ(law_name(f.law), "distance-coupled");
  EXPECT_EQ(std::get<DistanceCoupledParameters>(f.law).gain,
            (Eigen::MatrixXd(2, 2) << -5, 1, 0, -4).finished());
  EXPECT_EQ(std::get<DistanceCoupledParameters>(f.law).pairs.kind, PairSet::Kind::reference);
  EXPECT_DOUBLE_EQ(f.start.perturbation, 2.5);
  EXPECT_EIGEN_NEAR(f.start.rotation, Eigen::MatrixXd(rotation_2d(30)), 1e-15);
  EXPECT_EQ(f.start.translation, Eigen::Vector2d(1, 2));
  EXPECT_EQ(f.noise.kind, NoiseModel::Kind::gaussian);
  EXPECT_EQ(s.seed, 12u);
  EXPECT_EQ(s.simulation.integrator, Integrator::rk4);
  EXPECT_EQ(s.simulation.record_every, 4);
}

TEST(FormationScenarioFile, GradientLawWithEdgesAnd3DRotation) {
  const Scenario s = parse(
      "task: formation\n"
      "formation: [[0, 0, 0], [10, 0, 0], [0, 10, 0], [0, 0, 10]]\n"
      "start: {perturbation: 1, rotation: {axis: [0, 0, 1], angle: 90}}\n"
      "controller: {law: gradient, gain: 0.02, edges: [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]}\n");
  const FormationScenario& f = s.formation();
  ASSERT_TRUE(std::holds_alternative<GradientParameters>(f.law));
  EXPECT_EQ(law_name(f.law), "gradient");
  EXPECT_DOUBLE_EQ(std::get<GradientParameters>(f.law).gain, 0.02);
  EXPECT_EQ(std::get<GradientParameters>(f.law).edges.size(), 6u);
  EXPECT_EIGEN_NEAR(f.start.rotation, Eigen::MatrixXd(rotation_3d(Eigen::Vector3d(0, 0, 1), 90)), 1e-15);
  const FormationProblem problem = prepare_formation(f);
  EXPECT_TRUE(std::get<GradientFormation>(problem.controller).is_complete_graph());
}

// Validated once: the parse prepares the problem (that is its validation) and keeps it, with
// the file's control; a scenario assembled in code is prepared on demand.
TEST(FormationScenarioFile, TheParseKeepsThePreparedProblem) {
  const Scenario s =
      parse(kHead + "start: {perturbation: 3}\ncontroller: {gain: -5}\ncontrol: {period: 0.05}\n");
  const auto problem = s.formation_problem();
  ASSERT_NE(problem, nullptr);
  EXPECT_EQ(problem.get(), s.formation_problem().get());  // the kept one, not a new preparation
  EXPECT_EQ(problem->control.period, 0.05);
  EXPECT_EQ(problem->target(), s.formation().formation);
  Scenario built;
  built.set_task(s.formation());
  const auto fresh = built.formation_problem();
  EXPECT_NE(fresh.get(), built.formation_problem().get());
  EXPECT_EQ(fresh->target(), problem->target());
  // A task replaced after parsing is prepared anew: the kept problem never outlives its task.
  Scenario edited = s;
  FormationScenario moved = s.formation();
  moved.formation.array() += 1.0;
  edited.set_task(moved);
  EXPECT_EQ(edited.formation_problem()->target(), moved.formation);
  EXPECT_EQ(s.formation_problem().get(), problem.get());

  const Scenario h = parse(
      "task: homing\nanchors: [[0, 0], [10, 0], [0, 10]]\ncontroller: {gain: -5}\nagents: [{start: [1, 2]}]\n"
      "control: {period: 0.05, delay: 1}\n");
  const auto prepared = h.prepared_homing();
  EXPECT_EQ(prepared.get(), h.prepared_homing().get());
  EXPECT_EQ(prepared->problem.control.delay, 1);
  EXPECT_TRUE(prepared->prediction.sampled.has_value());
}

TEST(FormationScenarioFile, BothLawsGetTheSameStartFromTheSameFile) {
  const std::string rest = "start: {perturbation: 3}\nseed: 4\n";
  const Scenario dc = parse(kHead + rest + "controller: {gain: -5}\n");
  const Scenario gr = parse(kHead + rest + "controller: {law: gradient, gain: 0.01}\n");
  EXPECT_TRUE(std::holds_alternative<DistanceCoupledParameters>(dc.formation().law));  // the default law
  EXPECT_EQ(formation_start(dc.formation(), dc.seed), formation_start(gr.formation(), gr.seed));
}

TEST(FormationScenarioFile, ExplicitPositions) {
  const Scenario s =
      parse(kHead + "start: {positions: [[1, 2], [9, 1], [11, 9], [0, 12]]}\ncontroller: {gain: -5}\n");
  EXPECT_EQ(formation_start(s.formation(), s.seed).col(3), Eigen::Vector2d(0, 12));
}

TEST(FormationScenarioFile, LocatedErrors) {
  EXPECT_EQ(error_of(kHead + "start: {positions: [[1, 2], [9, 1]]}\ncontroller: {gain: -5}\n"),
            "test.yaml:3:20: start.positions: expected a list of 4 points, one per agent of 'formation', got "
            "a list of 2 items");
  EXPECT_NE(
      error_of(
          kHead +
          "start: {positions: [[1, 2], [9, 1], [0, 0], [1, 1]], perturbation: 1}\ncontroller: {gain: -5}\n")
          .find("start.perturbation: give either 'positions' or"),
      std::string::npos);
  EXPECT_NE(error_of(kHead + "start: {perturbation: 1}\ncontroller: {law: gradient, gain: 0.1, pairs: all}\n")
                .find("controller.pairs: 'pairs' belongs to law: distance-coupled"),
            std::string::npos);
  EXPECT_NE(
      error_of(kHead + "start: {perturbation: 1}\ncontroller: {law: gradient, gain: [[1, 0], [0, 1]]}\n")
          .find("controller.gain: expected a number k > 0"),
      std::string::npos);
  // The estimator's pairs are over agents here: the message says so (not "anchor").
  EXPECT_EQ(error_of(kHead + "start: {perturbation: 1}\ncontroller: {gain: -5, pairs: [[0, 1], [2, 7]]}\n"),
            "test.yaml:4:44: controller.pairs[1][1]: expected an agent index in [0, 3], got 7");
  EXPECT_EQ(error_of(kHead + "start: {perturbation: 1}\ncontroller: {gain: -5, pairs: {reference: 4}}\n"),
            "test.yaml:4:43: controller.pairs.reference: expected an agent index in [0, 3], got 4");
  EXPECT_NE(
      error_of(kHead + "start: {perturbation: 1}\ncontroller: {law: gradient, gain: 0.1, edges: [[0, 9]]}\n")
          .find("controller.edges[0][1]: expected an agent index in [0, 3], got 9"),
      std::string::npos);
  EXPECT_NE(
      error_of(kHead +
               "start: {perturbation: 1}\ncontroller: {law: gradient, gain: 0.1, edges: [[0, 1], [1, 0]]}\n")
          .find("test.yaml:4:56: controller.edges[1]: expected each edge once"),
      std::string::npos)
      << error_of(
             kHead +
             "start: {perturbation: 1}\ncontroller: {law: gradient, gain: 0.1, edges: [[0, 1], [1, 0]]}\n");
  EXPECT_NE(error_of(kHead + "start: {perturbation: 1}\ncontroller: {law: swarm, gain: 1}\n")
                .find("controller.law"),
            std::string::npos);
  EXPECT_NE(
      error_of(kHead + "start: {perturbation: -1}\ncontroller: {gain: -5}\n").find("start.perturbation"),
      std::string::npos);
  EXPECT_NE(error_of(kHead + "controller: {gain: -5}\n").find("start"), std::string::npos);
  EXPECT_NE(error_of(kHead + "start: {}\ncontroller: {gain: -5}\nagents: []\n").find("agents: unknown key"),
            std::string::npos);
  EXPECT_NE(
      error_of("task: formation\nformation: [[0, 0], [1, 1], [2, 2]]\nstart: {}\ncontroller: {gain: -5}\n")
          .find("test.yaml:2:12: formation: expected agents that span 2-D"),
      std::string::npos);
}

TEST(FormationScenarioFile, ExamplesParseAndPrepare) {
  for (const char* name : {"formation.yaml", "formation_gradient.yaml"}) {
    const Scenario s =
        load_scenario(std::string(dcoupling::testing::test_source_dir()) + "/examples/" + name);
    EXPECT_TRUE(s.is_formation()) << name;
    EXPECT_NO_THROW(prepare_formation(s.formation())) << name;
  }
}

namespace {
std::string agent_list(int m) {
  std::string points = "[";
  for (int k = 0; k < m; ++k)
    points += (k ? ", [" : "[") + std::to_string(k) + ", " + std::to_string(k * k % 7) + "]";
  return points + "]";
}
}  // namespace

TEST(FormationScenarioFile, RefusesMoreAgentsThanTheDocumentedLimit) {
  EXPECT_NE(
      error_of("task: formation\nformation: " + agent_list(10001) + "\nstart: {}\ncontroller: {gain: -5}\n")
          .find("formation: expected at most 10000 agents"),
      std::string::npos);
  EXPECT_NE(error_of("task: formation\nformation: " + agent_list(2001) +
                     "\nstart: {}\ncontroller: {law: gradient, gain: 0.1}\n")
                .find("formation: expected at most 2000 agents for law: gradient"),
            std::string::npos);
}

TEST(FormationScenarioFile, AcceptsLargeDistanceCoupledGroups) {
  // 4096 agents parse and prepare: the all-pairs model is no longer stored pair by pair.
  const std::string text =
      "task: formation\nformation: " + agent_list(4096) + "\nstart: {}\ncontroller: {gain: -5}\n";
  EXPECT_EQ(error_of(text), "(accepted)");
}
