// Sampled-data control through the real binary: `run` with control.period and delay (the
// trajectory holds still for the delay, summary.json's prediction is kind "sampled"),
// `check` and `check --json` print the verdict and the margins, and bad control keys exit 2
// with a located message and no output.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_harness.hpp"

using namespace dcoupling::testing;
namespace fs = std::filesystem;

namespace {

// C = -4 I, no anchor error: T c with T = 0.05 is 0.2 (stable up to delay 7:
// 2 sin(pi / 30) = 0.209 > 0.2 > 2 sin(pi / 34) = 0.185).
std::string homing_yaml(const std::string& control, const std::string& model = "") {
  return "task: homing\nanchors: [[-5, -5], [5, -5], [0, 5]]\ncontroller: {gain: -4}\n"
         "agents:\n  - {start: [1, 1], target: [0, 0]}\nsimulation: {dt: 0.01, duration: 2, converged_below: "
         "0}\n" +
         model + control;
}

}  // namespace

TEST(SampledCli, RunHoldsTheDelayAndWritesTheSampledPrediction) {
  for (const std::string model : {"", "agent_model: {dynamics: double-integrator, damping: 4}\n",
                                  "agent_model: {dynamics: unicycle, offset: 0.2}\n"}) {
    TempDir dir("sampled");
    write_file(dir / "s.yaml", homing_yaml("control: {period: 0.05, delay: 2}\n", model));
    const auto r = run_dcoupling(
        {"run", (dir / "s.yaml").string(), "--out", (dir / "out").string(), "--figures", "none"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto rows = csv_rows(read_file(dir / "out" / "trajectory.csv"));
    ASSERT_GT(rows.size(), 20u);
    // t = 0 .. 0.09 (the first 2 periods): no command yet, the ranging point stands still.
    for (std::size_t k = 1; k <= 10; ++k) {
      EXPECT_EQ(rows[k][2], rows[1][2]) << model << " row " << k;
      EXPECT_EQ(rows[k][3], rows[1][3]) << model << " row " << k;
    }
    EXPECT_NE(rows[14][2], rows[1][2])
        << model;  // it moves once the first command arrives (a double integrator a step later)
    const auto summary = nlohmann::json::parse(read_file(dir / "out" / "summary.json"));
    EXPECT_EQ(summary["control"]["period"], 0.05);
    EXPECT_EQ(summary["control"]["delay"], 2);
    EXPECT_EQ(summary["prediction"]["kind"], "sampled") << model;
    EXPECT_EQ(summary["prediction"]["sampled"]["delay"], 2);
    EXPECT_TRUE(summary["prediction"].contains("continuous"));
    if (model.empty()) {
      EXPECT_EQ(summary["prediction"]["verdict"], "stable");
      EXPECT_EQ(summary["prediction"]["sampled"]["largest_stable_delay"], 7);
      EXPECT_NEAR(summary["prediction"]["sampled"]["largest_stable_period"].get<double>(),
                  2.0 * std::sin(3.14159265358979323846 / 10.0) / 4.0, 1e-6);
      EXPECT_EQ(summary["status"], "max_time");
    }
  }
}

TEST(SampledCli, WithoutControlThePredictionStaysContinuous) {
  TempDir dir("sampled");
  write_file(dir / "s.yaml", homing_yaml(""));
  const auto r = run_dcoupling({"check", "--json", (dir / "s.yaml").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["prediction"]["kind"], "continuous");
  EXPECT_FALSE(j["prediction"].contains("sampled"));
  EXPECT_FALSE(j.contains("control"));
}

TEST(SampledCli, CheckPrintsTheVerdictAndBothMargins) {
  TempDir dir("sampled");
  // T c = 0.6 with delay 1 (< 1): stable; the largest stable delay at T = 0.15 is 2 (0.6 < 0.618).
  write_file(dir / "s.yaml", homing_yaml("control: {period: 0.15, delay: 1}\n"));
  const auto r = run_dcoupling({"check", (dir / "s.yaml").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("sampled data: period 0.15 s (15 steps of dt), delay 1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("-> stable"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("largest stable period at delay 1: 0.25 s"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("largest stable delay at period 0.15: 2 periods"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("prediction for this run: stable (sampled data)"), std::string::npos) << r.out;

  // Delay 3 at the same period: T c = 0.6 > 2 sin(pi / 14) = 0.445: unstable, and a warning.
  write_file(dir / "u.yaml", homing_yaml("control: {period: 0.15, delay: 3}\n"));
  const auto u = run_dcoupling({"check", "--json", (dir / "u.yaml").string()});
  ASSERT_EQ(u.exit_code, 0) << u.err;
  const auto j = nlohmann::json::parse(u.out);
  EXPECT_EQ(j["prediction"]["kind"], "sampled");
  EXPECT_EQ(j["prediction"]["verdict"], "unstable");
  EXPECT_EQ(j["prediction"]["continuous"]["verdict"], "stable");
  EXPECT_EQ(j["prediction"]["sampled"]["largest_stable_delay"], 2);
  EXPECT_GT(j["prediction"]["sampled"]["spectral_radius"].get<double>(), 1.0);
  ASSERT_FALSE(j["warnings"].empty());
  EXPECT_NE(j["warnings"].back().get<std::string>().find("sampled-data loop"), std::string::npos);
}

TEST(SampledCli, FormationCheckCarriesTheSampledPrediction) {
  TempDir dir("sampled");
  write_file(dir / "f.yaml",
             // An unperturbed start: the prediction is at X_eq itself (a perturbed one meets X_eq
             // rotated by its Kabsch angle, where the margins differ: test_rotation_band.py).
             "task: formation\nformation: [[-5, -5], [5, -5], [5, 5], [-5, 5]]\nstart: {perturbation: 0}\n"
             "controller: {law: distance-coupled, gain: -5}\nsimulation: {dt: 0.01, duration: 1}\n"
             "control: {period: 0.02, delay: 1}\n");
  const auto r = run_dcoupling({"check", "--json", (dir / "f.yaml").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["prediction"]["kind"], "sampled");
  // J's largest transverse eigenvalue is 2 alpha = -10: with delay 1, stable iff 10 T < 1.
  EXPECT_NEAR(j["prediction"]["sampled"]["largest_stable_period"].get<double>(), 0.1, 1e-6);
  EXPECT_EQ(j["prediction"]["verdict"], "stable");
  const auto run =
      run_dcoupling({"run", (dir / "f.yaml").string(), "--out", (dir / "out").string(), "--figures", "none"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(nlohmann::json::parse(read_file(dir / "out" / "summary.json"))["prediction"]["kind"], "sampled");
}

TEST(SampledCli, BadControlKeysAreLocatedAndWriteNothing) {
  for (const auto& [control, expected] : std::vector<std::pair<std::string, std::string>>{
           {"control: {period: 0.025}\n",
            "s.yaml:7:19: control.period: expected a positive whole multiple of simulation.dt = 0.01"},
           {"control: {period: 0.05, delay: -1}\n", "s.yaml:7:32: control.delay"},
           {"control: {delay: 1}\n", "s.yaml:7:18: control.delay"},
           {"control: {period: 0.05, latency: 1}\n", "latency"}}) {
    TempDir dir("sampled");
    write_file(dir / "s.yaml", homing_yaml(control));
    const auto r = run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "out").string()});
    EXPECT_EQ(r.exit_code, 2) << control;
    EXPECT_NE(r.err.find(expected), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "out")) << control;
  }
}
