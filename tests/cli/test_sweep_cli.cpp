// `dcoupling sweep` through the real binary: byte-identical output for any thread count,
// a real figure, and usage errors.
#include <gtest/gtest.h>

#include "cli_harness.hpp"

using namespace dcoupling::testing;

namespace {
const char* kScenario =
    "task: homing\n"
    "anchors: [[-5, -5], [5, -5], [0, 5], [4, 4]]\n"
    "controller: {gain: -5}\n"
    "agents:\n  - {start: [1, 1]}\n"
    "noise: {model: uniform, magnitude: 0.3}\n"
    "seed: 5\n"
    "simulation: {dt: 0.01, duration: 20, converged_below: 0.05, diverged_above: 1.0e4}\n";
}

TEST(SweepCli, OutputIsByteIdenticalForOneAndTwoThreads) {
  TempDir dir("sweep");
  write_file(dir / "s.yaml", kScenario);
  const std::string scenario = (dir / "s.yaml").string();
  const auto one = run_dcoupling({"sweep", scenario, "--rotations", "-360:360:30", "--perturbations", "0:2:1",
                                  "--trials", "6", "--threads", "1", "--out", (dir / "one").string()});
  const auto two = run_dcoupling({"sweep", scenario, "--rotations", "-360:360:30", "--perturbations", "0:2:1",
                                  "--trials", "6", "--threads", "2", "--out", (dir / "two").string()});
  ASSERT_EQ(one.exit_code, 0) << one.err;
  ASSERT_EQ(two.exit_code, 0) << two.err;
  const std::string csv = read_file(dir / "one/roa.csv");
  EXPECT_EQ(csv, read_file(dir / "two/roa.csv"));
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "rotation_deg,perturbation,trials,converged,diverged,undecided,diverged_fraction,predicted_"
            "stable,prediction");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 25 * 3);
}

TEST(SweepCli, RotationSweepWritesTheContractColumnsAndARealFigure) {
  TempDir dir("sweep");
  write_file(dir / "s.yaml", kScenario);
  const auto r = run_dcoupling({"sweep", (dir / "s.yaml").string(), "--rotations", "-180:180:45", "--trials",
                                "4", "--out", (dir / "out").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string csv = read_file(dir / "out/roa.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "rotation_deg,trials,converged,diverged,undecided,diverged_fraction,predicted_stable,prediction");
  EXPECT_NE(csv.find("\n0,4,4,0,0,0,1,stable\n"), std::string::npos) << csv;      // theta = 0 converges
  EXPECT_NE(csv.find("\n180,4,0,4,0,1,0,unstable\n"), std::string::npos) << csv;  // theta = 180 diverges
  const std::string png = read_file(dir / "out/roa.png");
  ASSERT_GT(png.size(), 1000u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  const std::string svg = read_file(dir / "out/roa.svg");
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_NE(svg.find("diverged fraction (simulated)"), std::string::npos);
  EXPECT_NE(svg.find("<path"), std::string::npos);
  EXPECT_NE(read_file(dir / "out/roa.gp").find("roa.csv"), std::string::npos);
}

TEST(SweepCli, BadRangesAndMissingAxesExitTwo) {
  TempDir dir("sweep");
  write_file(dir / "s.yaml", kScenario);
  const std::string s = (dir / "s.yaml").string();
  auto r = run_dcoupling({"sweep", s, "--rotations", "0:10", "--trials", "2", "--out", (dir / "o").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("FROM:TO:STEP"), std::string::npos) << r.err;
  EXPECT_EQ(run_dcoupling({"sweep", s, "--rotations", "0:10:-1", "--out", (dir / "o").string()}).exit_code,
            2);
  EXPECT_EQ(run_dcoupling({"sweep", s, "--trials", "3", "--out", (dir / "o").string()}).exit_code, 2);
  EXPECT_EQ(run_dcoupling({"sweep", s, "--rotations", "0:1:1", "--trials", "0"}).exit_code, 2);
  EXPECT_FALSE(std::filesystem::exists(dir / "o"));
}

TEST(SweepCli, FormationRotationSweepIsDeterministicAndFollowsTheHomingBound) {
  TempDir dir("sweep");
  write_file(dir / "f.yaml",
             "task: formation\n"
             "formation: [[-5, -5], [5, -5], [5, 5], [-5, 5]]\n"
             "start: {perturbation: 0.1}\n"
             "controller: {law: distance-coupled, gain: -5}\n"
             "seed: 3\n"
             "simulation: {dt: 0.01, duration: 30, converged_below: 1.0e-6, diverged_above: 1.0e6}\n");
  const std::string s = (dir / "f.yaml").string();
  const auto one = run_dcoupling({"sweep", s, "--rotations", "0:180:60", "--trials", "6", "--threads", "1",
                                  "--out", (dir / "one").string()});
  const auto two = run_dcoupling({"sweep", s, "--rotations", "0:180:60", "--trials", "6", "--threads", "2",
                                  "--out", (dir / "two").string()});
  ASSERT_EQ(one.exit_code, 0) << one.err;
  ASSERT_EQ(two.exit_code, 0) << two.err;
  const std::string csv = read_file(dir / "one/roa.csv");
  EXPECT_EQ(csv, read_file(dir / "two/roa.csv"));
  EXPECT_NE(csv.find("\n0,6,6,0,0,0,1,stable\n"), std::string::npos)
      << csv;  // theta = 0: every trial converges
  EXPECT_NE(csv.find("\n60,6,6,0,0,0,1,stable\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find(",0,unstable\n"), std::string::npos)
      << csv;  // 120 and 180 lie in the predicted unstable band
}
