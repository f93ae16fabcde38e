// Predictions through the real binary: the verdict words of `check`, summary.json's
// prediction (verdict, integrator_stable, warnings), roa.csv's prediction column and its
// shading, the rotated-start formation, ill-conditioned anchors and the RK4 / noise-stream
// / weighted-refinement contracts.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_harness.hpp"
#include "dcoupling/control/formation_controller.hpp"
#include "dcoupling/core/random.hpp"
#include "dcoupling/estimation/distance_coupled_estimator.hpp"
#include "dcoupling/geometry/transform.hpp"
#include "dcoupling/io/number_format.hpp"

using namespace dcoupling::testing;
namespace fs = std::filesystem;

namespace {

const char* kHomingHead =
    "task: homing\n"
    "anchors: [[-5, -5], [5, -5], [0, 5]]\n"
    "agents:\n  - {start: [1, 1], target: [0, 0]}\n";

std::string homing_yaml(const std::string& gain, const std::string& rotation,
                        const std::string& simulation = "") {
  std::string y = kHomingHead;
  y += "controller: {gain: " + gain + "}\n";
  if (!rotation.empty()) y += "anchor_error: {rotation: " + rotation + "}\n";
  y += "simulation: {" + (simulation.empty() ? std::string("dt: 0.01, duration: 1") : simulation) + "}\n";
  return y;
}

std::string formation_yaml(const std::string& gain, const std::string& start,
                           const std::string& law = "distance-coupled",
                           const std::string& simulation = "dt: 0.01, duration: 2") {
  return "task: formation\nformation: [[-5, -5], [5, -5], [5, 5], [-5, 5]]\nstart: " + start +
         "\ncontroller: {law: " + law + ", gain: " + gain + "}\nsimulation: {" + simulation + "}\n";
}

fs::path write_scenario(const TempDir& dir, const std::string& yaml, const std::string& name = "s.yaml") {
  write_file(dir / name, yaml);
  return dir / name;
}

nlohmann::json run_summary(const TempDir& dir, const fs::path& scenario, CommandResult* out = nullptr) {
  const auto r = run_dcoupling({"run", scenario.string(), "--out", (dir / "out").string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  if (out) *out = r;
  return nlohmann::json::parse(read_file(dir / "out" / "summary.json"));
}

}  // namespace

TEST(PredictionCli, RotationNinetyAndMinus270AreMarginalInCheckAndSummary) {
  for (const char* rotation : {"90", "-270"}) {
    SCOPED_TRACE(rotation);
    TempDir dir("pred");
    const auto scenario = write_scenario(dir, homing_yaml("-1", rotation));
    const auto check = run_dcoupling({"check", scenario.string()});
    ASSERT_EQ(check.exit_code, 0) << check.err;
    EXPECT_NE(check.out.find("predicted marginal"), std::string::npos) << check.out;
    EXPECT_NE(check.out.find("on the imaginary axis"), std::string::npos) << check.out;
    EXPECT_EQ(check.out.find("UNSTABLE"), std::string::npos) << check.out;
    const auto summary = run_summary(dir, scenario);
    EXPECT_EQ(summary["prediction"]["verdict"], "marginal");
    EXPECT_EQ(summary["prediction"]["stable"], false);
  }
  TempDir dir("pred");
  const auto stable = run_summary(dir, write_scenario(dir, homing_yaml("-1", "45")));
  EXPECT_EQ(stable["prediction"]["verdict"], "stable");
  EXPECT_EQ(stable["prediction"]["stable"], true);
  EXPECT_EQ(stable["prediction"]["integrator_stable"], true);
  EXPECT_TRUE(stable["warnings"].empty());
}

TEST(PredictionCli, ZeroGainIsMarginalNotExpectDivergence) {
  TempDir dir("pred");
  const auto scenario = write_scenario(dir, homing_yaml("0", ""));
  const auto check = run_dcoupling({"check", scenario.string()});
  ASSERT_EQ(check.exit_code, 0) << check.err;
  EXPECT_NE(check.out.find("predicted marginal"), std::string::npos) << check.out;
  EXPECT_EQ(check.err.find("expect divergence"), std::string::npos) << check.err;
  EXPECT_EQ(run_summary(dir, scenario)["prediction"]["verdict"], "marginal");
}

TEST(PredictionCli, SkewFormationGainIsMarginalWithPolynomialGrowth) {
  TempDir dir("pred");
  // An unperturbed start, so the prediction is at X_eq itself (at a rotated equilibrium the
  // skew gain's C R(θ)ᵀ leaves the axis).
  const auto scenario = write_scenario(dir, formation_yaml("[[0, 5], [-5, 0]]", "{perturbation: 0}"));
  const auto check = run_dcoupling({"check", scenario.string()});
  ASSERT_EQ(check.exit_code, 0) << check.err;
  EXPECT_NE(check.out.find("marginal (polynomial growth)"), std::string::npos) << check.out;
  EXPECT_EQ(check.out.find("UNSTABLE"), std::string::npos) << check.out;
  const auto summary = run_summary(dir, scenario);
  EXPECT_EQ(summary["prediction"]["verdict"], "marginal");
  EXPECT_EQ(summary["prediction"]["polynomial_growth"], true);
  EXPECT_EQ(summary["linearization"]["marginal"], true);
}

TEST(PredictionCli, EulerAtHalfAStepWarnsWithTheLargestStableDt) {
  TempDir dir("pred");
  const auto scenario =
      write_scenario(dir, homing_yaml("-5", "", "integrator: euler, dt: 0.5, duration: 20"));
  const auto check = run_dcoupling({"check", scenario.string()});
  ASSERT_EQ(check.exit_code, 0) << check.err;
  EXPECT_NE(check.err.find("largest stable dt is 0.4"), std::string::npos) << check.err;
  EXPECT_NE(check.out.find("does NOT keep the linearised loop stable"), std::string::npos) << check.out;
  CommandResult r;
  const auto summary = run_summary(dir, scenario, &r);
  EXPECT_EQ(summary["prediction"]["verdict"], "stable");
  EXPECT_EQ(summary["prediction"]["integrator_stable"], false);
  EXPECT_DOUBLE_EQ(summary["prediction"]["largest_stable_dt"].get<double>(), 0.4);
  ASSERT_EQ(summary["warnings"].size(), 1u);
  EXPECT_NE(summary["warnings"][0].get<std::string>().find("0.4"), std::string::npos);
  EXPECT_EQ(summary["status"], "diverged");  // what the warning predicted
  // RK4 at the same dt keeps it stable; a formation gets the same check (-5 and -10 modes: 0.2).
  const auto rk4 =
      run_summary(dir, write_scenario(dir, homing_yaml("-5", "", "integrator: rk4, dt: 0.5, duration: 20")));
  EXPECT_EQ(rk4["prediction"]["integrator_stable"], true);
  EXPECT_EQ(rk4["status"], "converged");
  const auto formation =
      run_summary(dir, write_scenario(dir, formation_yaml("-5", "{perturbation: 0.1}", "distance-coupled",
                                                          "integrator: euler, dt: 0.25, duration: 30")));
  EXPECT_EQ(formation["prediction"]["integrator_stable"], false);
  // At the start's rotation θ the shears 2 α e^{±iθ} decide: |1 + dt 2 α e^{iθ}| < 1 iff dt < 0.2 cos θ.
  const double theta = formation["prediction"]["start_rotation"].get<double>() * M_PI / 180.0;
  EXPECT_NEAR(formation["prediction"]["largest_stable_dt"].get<double>(), 0.2 * std::cos(theta), 1e-9);
  // The discrete loop leaves X_eq (it settles on a large orbit here instead of converging).
  EXPECT_NE(formation["status"], "converged");
  EXPECT_GT(formation["final_W"].get<double>(), 10 * formation["initial_W"].get<double>());
}

TEST(PredictionCli, CheckOnARotatedFormationReportsBothEquilibria) {
  TempDir dir("pred");
  const auto scenario = write_scenario(dir, formation_yaml("-5", "{perturbation: 0.1, rotation: 120}"));
  const auto check = run_dcoupling({"check", scenario.string()});
  ASSERT_EQ(check.exit_code, 0) << check.err;
  const auto at_target = check.out.find("linearised at X_eq:");
  const auto at_start = check.out.find("linearised at R X_eq + r");
  ASSERT_NE(at_target, std::string::npos) << check.out;
  ASSERT_NE(at_start, std::string::npos) << check.out;
  EXPECT_NE(check.out.substr(at_target, at_start - at_target).find("locally stable"), std::string::npos)
      << check.out;
  EXPECT_NE(check.out.substr(at_start).find("UNSTABLE"), std::string::npos) << check.out;
  EXPECT_NE(check.err.find("expect divergence"), std::string::npos) << check.err;
  const auto summary = run_summary(dir, scenario);
  EXPECT_EQ(summary["prediction"]["at"], "start_equilibrium");
  EXPECT_EQ(summary["prediction"]["verdict"], "unstable");
  EXPECT_EQ(summary["prediction"]["at_target"]["verdict"], "stable");
  EXPECT_EQ(summary["linearization"]["locally_stable"], true);
}

TEST(PredictionCli, SweepPredictionColumnFollowsTheLawThatIsRun) {
  TempDir dir("pred");
  // The gradient law is rotation-equivariant: predicted stable at every angle.
  const auto gradient =
      write_scenario(dir, formation_yaml("0.05", "{perturbation: 0.1}", "gradient"), "g.yaml");
  auto r = run_dcoupling({"sweep", gradient.string(), "--rotations", "0:180:90", "--trials", "2", "--out",
                          (dir / "g").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto rows = csv_rows(read_file(dir / "g" / "roa.csv"));
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[0].back(), "prediction");
  EXPECT_EQ(rows[0][rows[0].size() - 2], "predicted_stable");
  for (std::size_t i = 1; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].back(), "stable") << i;
    EXPECT_EQ(rows[i][rows[i].size() - 2], "1") << i;
  }
  // The figure's shading reads the prediction column.
  EXPECT_NE(read_file(dir / "g" / "roa.gp").find("strcol('prediction') eq 'unstable'"), std::string::npos);

  // The distance-coupled law at 0, 90, 180: stable, marginal, unstable.
  const auto dc = write_scenario(dir, formation_yaml("-5", "{perturbation: 0.1}"), "d.yaml");
  r = run_dcoupling(
      {"sweep", dc.string(), "--rotations", "0:180:90", "--trials", "2", "--out", (dir / "d").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  rows = csv_rows(read_file(dir / "d" / "roa.csv"));
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[1].back(), "stable");
  EXPECT_EQ(rows[2].back(), "marginal");
  EXPECT_EQ(rows[2][rows[2].size() - 2], "0");
  EXPECT_EQ(rows[3].back(), "unstable");

  // Perturbation only: the scenario's start.rotation (120) is predicted with.
  const auto rotated =
      write_scenario(dir, formation_yaml("-5", "{perturbation: 0.1, rotation: 120}"), "r.yaml");
  r = run_dcoupling({"sweep", rotated.string(), "--perturbations", "0.1:0.2:0.1", "--trials", "2", "--out",
                     (dir / "r").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  rows = csv_rows(read_file(dir / "r" / "roa.csv"));
  ASSERT_EQ(rows.size(), 3u);
  for (std::size_t i = 1; i < rows.size(); ++i) EXPECT_EQ(rows[i].back(), "unstable") << i;
}

TEST(PredictionCli, SweptRotationComposesWithTheAnchorError) {
  TempDir dir("pred");
  // anchor_error rotation 60 plus swept 0, 30, 60: 60 (stable), 90 (marginal), 120 (unstable).
  const auto scenario = write_scenario(dir, homing_yaml("-5", "60"));
  const auto r = run_dcoupling(
      {"sweep", scenario.string(), "--rotations", "0:60:30", "--trials", "2", "--out", (dir / "s").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = csv_rows(read_file(dir / "s" / "roa.csv"));
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[1].back(), "stable");
  EXPECT_EQ(rows[2].back(), "marginal");
  EXPECT_EQ(rows[3].back(), "unstable");
  const auto help = run_dcoupling({"sweep", "--help"});
  EXPECT_NE(help.out.find("on top of the scenario's own rotation"), std::string::npos) << help.out;
}

TEST(PredictionCli, IllConditionedAnchorsWarnAndStillEstimateAtRoundingLevel) {
  TempDir dir("pred");
  // Nearly collinear, off the axes: cond(A^T A) about 1e11, below the refusal threshold 1e12.
  const std::string yaml =
      "task: homing\nanchors: [[-10, -10], [10, 10], [-0.00005, 0.00005], [3.00005, 2.99995]]\n"
      "agents:\n  - {start: [3, 4], target: [1, 1]}\ncontroller: {gain: -5}\n"
      "simulation: {dt: 0.01, duration: 0.2}\n";
  const auto scenario = write_scenario(dir, yaml);
  const auto check = run_dcoupling({"check", scenario.string()});
  ASSERT_EQ(check.exit_code, 0) << check.err;
  EXPECT_NE(check.err.find("warning: anchors: cond(A^T A) = "), std::string::npos) << check.err;
  const auto summary = run_summary(dir, scenario);
  ASSERT_EQ(summary["warnings"].size(), 1u);
  EXPECT_NE(summary["warnings"][0].get<std::string>().find("nearly affinely dependent"), std::string::npos);
  EXPECT_GT(summary["anchor_condition_number"].get<double>(), 1e10);
  // Exact distances and exact anchors: the recorded estimate is the position.
  const auto rows = csv_rows(read_file(dir / "out" / "trajectory.csv"));
  ASSERT_GT(rows.size(), 10u);
  double worst = 0;
  for (std::size_t i = 1; i < rows.size(); ++i)
    for (int c = 0; c < 2; ++c)
      worst = std::max(worst, std::abs(std::stod(rows[i][2 + c]) - std::stod(rows[i][4 + c])));
  EXPECT_LT(worst, 1e-8);
  // Well-conditioned anchors: no warning.
  const auto plain = run_dcoupling({"check", write_scenario(dir, homing_yaml("-5", "")).string()});
  EXPECT_EQ(plain.err.find("warning"), std::string::npos) << plain.err;
}

TEST(ContractCli, RecordedEstimateUnderRk4IsTheFirstStageHomingAndFormation) {
  TempDir dir("pred");
  auto summary = run_summary(
      dir, write_scenario(
               dir, homing_yaml("-5", "", "integrator: rk4, dt: 0.05, duration: 1, converged_below: 0")));
  auto rows = csv_rows(read_file(dir / "out" / "trajectory.csv"));
  ASSERT_GT(rows.size(), 10u);
  for (std::size_t i = 1; i < rows.size(); ++i)
    for (int c = 0; c < 2; ++c)
      EXPECT_NEAR(std::stod(rows[i][4 + c]), std::stod(rows[i][2 + c]), 1e-12) << "row " << i;

  summary = run_summary(
      dir, write_scenario(dir, formation_yaml("-5", "{perturbation: 3}", "distance-coupled",
                                              "integrator: rk4, dt: 0.05, duration: 1, converged_below: 0")));
  rows = csv_rows(read_file(dir / "out" / "trajectory.csv"));
  // Rows grouped by agent: gather X(t) and the recorded X̃(t), then the library's exact estimate.
  std::map<std::string, Eigen::MatrixXd> positions, estimates;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    auto& X = positions.try_emplace(rows[i][0], Eigen::MatrixXd::Zero(2, 4)).first->second;
    auto& E = estimates.try_emplace(rows[i][0], Eigen::MatrixXd::Zero(2, 4)).first->second;
    const int k = std::stoi(rows[i][1]);
    for (int c = 0; c < 2; ++c) X(c, k) = std::stod(rows[i][2 + c]), E(c, k) = std::stod(rows[i][4 + c]);
  }
  ASSERT_GT(positions.size(), 10u);
  const Eigen::MatrixXd target = (Eigen::MatrixXd(2, 4) << -5, 5, 5, -5, -5, -5, 5, 5).finished();
  const dcoupling::DistanceCoupledFormation law(target, -5.0);
  dcoupling::FormationWorkspace ws(2, 4);
  Eigen::MatrixXd oracle(2, 4);
  for (const auto& [t, X] : positions) {
    law.estimate_exact(X, ws, oracle);
    EXPECT_LT((estimates[t] - oracle).cwiseAbs().maxCoeff(), 1e-9) << "t = " << t;
  }
}

// Oracle: agent k's Euler steps by hand, its noise from Rng(seed, {k}) anchor by anchor.
TEST(ContractCli, HomingAgentKNoiseStreamIsRngSeedK) {
  TempDir dir("pred");
  const std::string yaml =
      "task: homing\nanchors: [[-5, -5], [5, -5], [0, 5]]\n"
      "agents:\n  - {start: [1, 2]}\n  - {start: [-3, 1]}\n  - {start: [2, -2]}\n"
      "controller: {gain: -5}\nnoise: {model: uniform, magnitude: 0.5}\nseed: 9\n"
      "simulation: {dt: 0.01, duration: 0.3, converged_below: 0}\n";
  const auto summary = run_summary(dir, write_scenario(dir, yaml));
  Eigen::MatrixXd anchors(2, 3);
  anchors << -5, 5, 0, -5, -5, 5;
  const dcoupling::DistanceCoupledEstimator estimator(anchors);
  const double starts[3][2] = {{1, 2}, {-3, 1}, {2, -2}};
  for (std::uint64_t k = 0; k < 3; ++k) {
    dcoupling::Rng rng(9, {k});
    Eigen::Vector2d x(starts[k][0], starts[k][1]);
    for (int step = 0; step < 30; ++step) {
      Eigen::VectorXd d(3);
      for (int i = 0; i < 3; ++i) d[i] = (x - anchors.col(i)).norm() + rng.uniform(-0.5, 0.5);
      x += 0.01 * (-5.0 * estimator.estimate(d));
    }
    const auto& final_position = summary["agents"][k]["final"];
    EXPECT_NEAR(final_position[0].get<double>(), x[0], 1e-12) << "agent " << k;
    EXPECT_NEAR(final_position[1].get<double>(), x[1], 1e-12) << "agent " << k;
  }
}

// The weighted refinement minimises sum_i (r_i - |x - a_i|)^2 / sigma_i^2: its gradient
// vanishes at the reported position, while the 1/sigma-weighted one does not.
TEST(ContractCli, LocateRefineWeightsReachesTheInverseVarianceOptimum) {
  TempDir dir("pred");
  Eigen::MatrixXd anchors(2, 5);
  anchors << 0, 10, 10, 0, 5, 0, 0, 10, 10, -3;
  const double sigma[5] = {0.05, 0.5, 0.1, 2.0, 0.3};
  std::string anchors_csv = "anchor_id,x,y\n", weights_csv = "anchor_id,sigma\n",
              ranges_csv = "t,anchor_id,range\n";
  dcoupling::Rng rng(2024);
  const Eigen::Vector2d truth(3.3, 6.1);
  Eigen::VectorXd range(5);
  for (int i = 0; i < 5; ++i) {
    anchors_csv += std::to_string(i) + "," + dcoupling::io::format_number(anchors(0, i)) + "," +
                   dcoupling::io::format_number(anchors(1, i)) + "\n";
    weights_csv += std::to_string(i) + "," + dcoupling::io::format_number(sigma[i]) + "\n";
    range[i] = (truth - anchors.col(i)).norm() + rng.uniform(-0.4, 0.4);
    ranges_csv += "0," + std::to_string(i) + "," + dcoupling::io::format_number(range[i]) + "\n";
  }
  write_file(dir / "a.csv", anchors_csv);
  write_file(dir / "w.csv", weights_csv);
  write_file(dir / "r.csv", ranges_csv);
  const auto r =
      run_dcoupling({"locate", "--anchors", (dir / "a.csv").string(), "--ranges", (dir / "r.csv").string(),
                     "--refine", "--robust", "off", "--weights", (dir / "w.csv").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = csv_rows(r.out);
  ASSERT_EQ(rows.size(), 2u) << r.out;
  std::size_t xcol = 0;
  while (xcol < rows[0].size() && rows[0][xcol] != "x") ++xcol;
  ASSERT_LT(xcol + 1, rows[0].size());
  const Eigen::Vector2d x(std::stod(rows[1][xcol]), std::stod(rows[1][xcol + 1]));
  const auto gradient = [&](double power) {
    Eigen::Vector2d g = Eigen::Vector2d::Zero();
    for (int i = 0; i < 5; ++i) {
      const Eigen::Vector2d e = x - anchors.col(i);
      g += -2.0 / std::pow(sigma[i], power) * (range[i] - e.norm()) * e / e.norm();
    }
    return g;
  };
  EXPECT_LT(gradient(2).norm(), 1e-7 * (1.0 / (0.05 * 0.05))) << gradient(2).transpose();
  EXPECT_GT(gradient(1).norm(), 1e-2) << "the 1/sigma optimum would be a different point";
}

// Issue 26 item 6: Euler on a marginal loop (90° rotation, gain -5) diverges; check, run and
// summary.json say so (|1 + 0.05 i| = 1.00125 > 1, no Euler dt is stable, RK4's 2 sqrt(2) / 5).
TEST(PredictionCli, EulerOnAMarginalLoopWarnsInCheckRunAndSummary) {
  TempDir dir("pred");
  const auto scenario =
      write_scenario(dir, homing_yaml("-5", "90", "integrator: euler, dt: 0.01, duration: 5"));
  const auto check = run_dcoupling({"check", scenario.string()});
  ASSERT_EQ(check.exit_code, 0) << check.err;
  EXPECT_NE(check.out.find("the discretised loop is unstable"), std::string::npos) << check.out;
  EXPECT_NE(
      check.err.find("warning: simulation: euler at dt = 0.01 makes the marginal linearised loop unstable"),
      std::string::npos)
      << check.err;
  EXPECT_NE(check.err.find("rk4 is stable for dt below 0.565685"), std::string::npos) << check.err;
  CommandResult r;
  const auto summary = run_summary(dir, scenario, &r);
  EXPECT_NE(r.err.find("makes the marginal linearised loop unstable"), std::string::npos) << r.err;
  EXPECT_EQ(summary["prediction"]["verdict"], "marginal");
  EXPECT_EQ(summary["prediction"]["integrator_verdict"], "unstable");
  ASSERT_EQ(summary["warnings"].size(), 1u);
  EXPECT_NE(summary["warnings"][0].get<std::string>().find("no dt is stable with euler"), std::string::npos);
  // What the warning says: V = |x - x*|² grows from 2 by 1.00125² a step, 1.00125^1000 = 3.5 in 500 steps.
  EXPECT_NEAR(summary["agents"][0]["final_V"].get<double>(), 2.0 * std::pow(1.0025, 500), 0.01);
}

// dt 1e-17 keeps the stable loop stable (1 + dt λ rounds to 1; |R|² - 1 < 0 exactly): no warning.
TEST(PredictionCli, ATinyDtIsNotReportedUnstable) {
  TempDir dir("pred");
  const auto scenario =
      write_scenario(dir, homing_yaml("-5", "", "integrator: euler, dt: 1e-17, duration: 1e-15"));
  const auto check = run_dcoupling({"check", "--json", scenario.string()});
  ASSERT_EQ(check.exit_code, 0) << check.err;
  const auto j = nlohmann::json::parse(check.out);
  EXPECT_EQ(j["prediction"]["integrator_stable"], true);
  EXPECT_EQ(j["prediction"]["integrator_verdict"], "stable");
  EXPECT_TRUE(j["warnings"].empty()) << j["warnings"];
  EXPECT_EQ(check.err.find("makes the stable"), std::string::npos) << check.err;
}

// Issue 26 item 4: a gradient group beyond the dense limit is `unknown`, with the reason, in
// check, check --json and summary.json; never `stable` without analysis.
TEST(PredictionCli, LargeGradientGroupIsUnknownWithTheReason) {
  TempDir dir("pred");
  std::string y = "task: formation\nformation: [";
  for (int k = 0; k < 201; ++k)
    y += (k ? ", [" : "[") + std::to_string(k % 20) + ", " + std::to_string(k / 20 + (k % 7) * 0.1) + "]";
  y += "]\nstart: {perturbation: 0.01}\ncontroller: {law: gradient, gain: 0.001}\nsimulation: {dt: 0.01, "
       "duration: 0.02}\n";
  const auto scenario = write_scenario(dir, y);
  const auto check = run_dcoupling({"check", scenario.string()});
  ASSERT_EQ(check.exit_code, 0) << check.err;
  EXPECT_NE(
      check.out.find(
          "prediction for this run: unknown (not computed: the gradient law is linearised for n m <= 400"),
      std::string::npos)
      << check.out;
  const auto json = run_dcoupling({"check", "--json", scenario.string()});
  ASSERT_EQ(json.exit_code, 0) << json.err;
  const auto j = nlohmann::json::parse(json.out);
  EXPECT_EQ(j["prediction"]["verdict"], "unknown");
  EXPECT_NE(j["prediction"]["reason"].get<std::string>().find("this group has 402"), std::string::npos);
  const auto summary = run_summary(dir, scenario);
  EXPECT_EQ(summary["prediction"]["verdict"], "unknown");
  EXPECT_EQ(summary["prediction"]["stable"], false);
  ASSERT_FALSE(summary["warnings"].empty());
  EXPECT_NE(summary["warnings"][0].get<std::string>().find("prediction: unknown"), std::string::npos);
}
