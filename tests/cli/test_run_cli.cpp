// `dcoupling run` and `dcoupling check` through the real binary.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_harness.hpp"

using namespace dcoupling::testing;
namespace fs = std::filesystem;

namespace {

std::vector<std::string> header_of(const std::string& csv) {
  std::vector<std::string> columns;
  std::stringstream line(csv.substr(0, csv.find('\n')));
  for (std::string c; std::getline(line, c, ',');) columns.push_back(c);
  return columns;
}

std::vector<fs::path> example_scenarios() {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(source_dir() / "examples"))
    if (e.path().extension() == ".yaml") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

TEST(RunCli, EveryExampleWritesTheContractFiles) {
  const auto examples = example_scenarios();
  ASSERT_GE(examples.size(), 3u);
  for (const auto& example : examples) {
    SCOPED_TRACE(example.string());
    TempDir dir("run");
    const auto r = run_dcoupling({"run", example.string(), "--out", dir.path().string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    for (const auto& name : list_files(dir.path()))
      EXPECT_EQ(name.find(".partial"), std::string::npos) << name;
    // The error-over-time figure always; the trajectory figure for planar scenarios.
    const std::string png = read_file(dir / "error.png");
    EXPECT_GT(png.size(), 1000u);
    EXPECT_EQ(png.substr(0, 4), std::string("\x89PNG", 4));
    EXPECT_NE(read_file(dir / "error.svg").find("<path"), std::string::npos);
    const auto summary = nlohmann::json::parse(read_file(dir / "summary.json"));
    for (const char* key : {"task", "status", "steps", "time"}) EXPECT_TRUE(summary.contains(key)) << key;
    const std::string status = summary["status"];
    EXPECT_TRUE(status == "converged" || status == "diverged" || status == "max_time") << status;
    const auto trajectory = header_of(read_file(dir / "trajectory.csv"));
    ASSERT_GE(trajectory.size(), 4u);
    EXPECT_EQ(trajectory[0], "t");
    EXPECT_EQ(trajectory[1], "agent");
    if (summary["task"] == "homing") {
      const int n = summary["dimension"];
      std::vector<std::string> expected{"t", "agent", "x", "y"};
      if (n == 3) expected.push_back("z");
      for (const char* c : {"est_x", "est_y"}) expected.push_back(c);
      if (n == 3) expected.push_back("est_z");
      EXPECT_EQ(trajectory, expected);
      EXPECT_EQ(header_of(read_file(dir / "metrics.csv")), (std::vector<std::string>{"t", "agent", "V"}));
      const auto& prediction = summary["prediction"];
      for (const char* key : {"stable", "eigenvalues", "equilibrium"})
        EXPECT_TRUE(prediction.contains(key)) << key;
      // Sampled data: the single integrator's loop lifted over the delay, n (d + 1) roots.
      const int lifted = prediction["kind"] == "sampled" ? 1 + summary["control"]["delay"].get<int>() : 1;
      EXPECT_EQ(prediction["eigenvalues"].size(), static_cast<std::size_t>(n * lifted));
      EXPECT_EQ(prediction["eigenvalues"][0].size(), 2u);  // [re, im]
      for (const auto& agent : summary["agents"])
        for (const char* key : {"start", "target", "equilibrium", "final", "final_V", "status"})
          EXPECT_TRUE(agent.contains(key)) << key;
    }
  }
}

TEST(RunCli, UnstableHomingDivergesAtTheThresholdWithFiniteOutput) {
  TempDir dir("run");
  ASSERT_EQ(run_dcoupling({"run", (source_dir() / "examples/homing_unstable.yaml").string(), "--out",
                           dir.path().string()})
                .exit_code,
            0);
  const auto summary = nlohmann::json::parse(read_file(dir / "summary.json"));
  EXPECT_EQ(summary["status"], "diverged");
  EXPECT_EQ(summary["prediction"]["stable"], false);
  // Only finite numbers are written, and the run stopped at the threshold.
  const std::string csv = read_file(dir / "trajectory.csv");
  EXPECT_EQ(csv.find("nan"), std::string::npos);
  EXPECT_EQ(csv.find("inf"), std::string::npos);
  const double final_norm =
      std::hypot(double(summary["agents"][0]["final"][0]), double(summary["agents"][0]["final"][1]));
  EXPECT_GT(final_norm, 1e6);
  EXPECT_LT(final_norm, 1e7);
}

TEST(RunCli, SameSeedSameBytesAndRerunReplacesFiles) {
  TempDir a("run"), b("run");
  const std::string scenario = (source_dir() / "examples/homing.yaml").string();
  ASSERT_EQ(run_dcoupling({"run", scenario, "--out", a.path().string()}).exit_code, 0);
  ASSERT_EQ(run_dcoupling({"run", scenario, "--out", b.path().string()}).exit_code, 0);
  for (const char* f : {"trajectory.csv", "metrics.csv"}) EXPECT_EQ(read_file(a / f), read_file(b / f)) << f;
  write_file(a / "trajectory.csv", "stale");
  ASSERT_EQ(run_dcoupling({"run", scenario, "--out", a.path().string()}).exit_code, 0);
  EXPECT_EQ(read_file(a / "trajectory.csv"), read_file(b / "trajectory.csv"));
}

TEST(RunCli, CheckPrintsPredictionAndConditioning) {
  const auto r = run_dcoupling({"check", (source_dir() / "examples/homing_unstable.yaml").string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("cond(A^T A)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("UNSTABLE"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("not Hurwitz"), std::string::npos) << r.err;
}

TEST(RunCli, BadScenarioExitsTwoNamingLineAndKeyAndWritesNothing) {
  TempDir dir("bad");
  const fs::path scenario = dir / "s.yaml";
  write_file(scenario,
             "task: homing\nanchors: [[-5, -5], [5, -5], [0, 5]]\ncontroller: {gain: -5}\n"
             "agents:\n  - {start: [3, 4], targt: [0, 0]}\n");
  const fs::path out = dir / "out";
  const auto r = run_dcoupling({"run", scenario.string(), "--out", out.string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("s.yaml:5:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("agents[0].targt"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("did you mean 'target'"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST(RunCli, UsageErrorsExitTwo) {
  EXPECT_EQ(run_dcoupling({}).exit_code, 2);
  EXPECT_EQ(run_dcoupling({"run"}).exit_code, 2);
  EXPECT_EQ(run_dcoupling({"frobnicate"}).exit_code, 2);
  EXPECT_EQ(run_dcoupling({"run", "/nonexistent/scenario.yaml"}).exit_code, 2);
  EXPECT_EQ(run_dcoupling({"--help"}).exit_code, 0);
}
