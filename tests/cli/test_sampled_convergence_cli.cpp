// Sampled-data runs are judged on the whole state the loop carries, at sample instants
// (the positions alone can pass through x* between samples): a loop whose held command carries the agent
// through x* mid-period is not `converged`, and over a `--vary control.period` sweep the measured outcome
// agrees with the verdict in every cell away from the boundary. The oracles are the exact sampled loop
// written here from the maths: with C = alpha I and no anchor error, x_{k+1} - x* =
// (x_k - x*) + T alpha (x_{k-d} - x*), stable iff T |alpha| < 2 sin(pi / (2 (2 d + 1))).
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_harness.hpp"

using namespace dcoupling::testing;

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string issue_homing(const std::string& simulation, const std::string& control) {
  return "task: homing\nanchors: [[-5, -5], [5, -5], [0, 5]]\ncontroller: {gain: -5}\n"
         "agents: [{start: [3, 4]}]\nsimulation: " +
         simulation + "\ncontrol: " + control + "\n";
}

nlohmann::json run_summary(const TempDir& dir, const std::string& yaml) {
  write_file(dir / "s.yaml", yaml);
  const auto r =
      run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "out").string(), "--figures", "none"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return nlohmann::json::parse(read_file(dir / "out" / "summary.json"));
}

}  // namespace

// The issue's first case: T alpha = -2.5, so x_k - x* = (-1.5)^k (x_0 - x*) at the samples;
// mid-period (t = 0.2) the held command carries the agent through x* and on. |x_0| = 5:
// |x| passes 1e6 during period 30 (5 * 1.5^30 = 9.6e5 at t = 15, 1.4e6 at t = 15.5).
TEST(SampledConvergenceCli, AHeldCommandThroughXStarMidPeriodIsNotConvergence) {
  TempDir dir("sampled_conv");
  const auto s = run_summary(
      dir, issue_homing("{integrator: euler, dt: 0.01, duration: 20}", "{period: 0.5, delay: 0}"));
  EXPECT_EQ(s["prediction"]["verdict"], "unstable");
  EXPECT_NEAR(s["prediction"]["sampled"]["spectral_radius"].get<double>(), 1.5, 1e-9);
  EXPECT_EQ(s["status"], "diverged");
  const double t = s["time"].get<double>();
  EXPECT_GT(t, 15.0);
  EXPECT_LE(t, 15.5);
}

// The issue's second case: period = dt = 0.2, delay 2: T alpha = -1, x_{k+1} = x_k - x_{k-2}
// (x* = 0), a loop with spectral radius > 1 (z^3 - z^2 + 1 has a root of modulus 1.151).
// It passes x* at step 3 (x_3 = x_0 - x_0 = 0 with the queue still full) and grows on.
TEST(SampledConvergenceCli, AQueuedCommandStillToComeIsNotConvergence) {
  TempDir dir("sampled_conv");
  const auto s =
      run_summary(dir, issue_homing("{integrator: euler, dt: 0.2, duration: 8}", "{period: 0.2, delay: 2}"));
  EXPECT_EQ(s["prediction"]["verdict"], "unstable");
  EXPECT_NE(s["status"], "converged");
  // The recursion written out: x_0 = x_1 = x_2 = x_0 (no command yet), then x_{k+1} = x_k - x_{k-2}.
  std::vector<double> x = {1.0, 1.0, 1.0};
  while (x.size() <= 40) x.push_back(x[x.size() - 1] - x[x.size() - 3]);
  const double expected = std::abs(x[40]) * 5.0;  // |x_0 - x*| = 5
  ASSERT_GT(expected, 100.0);
  const auto& final_position = s["agents"][0]["final"];
  const double distance = std::hypot(final_position[0].get<double>(), final_position[1].get<double>());
  EXPECT_NEAR(distance, expected, 1e-9 * expected);
}

// A stable sampled run converges at a sample instant (a whole number of periods).
TEST(SampledConvergenceCli, AStableSampledRunConvergesAtASampleInstant) {
  TempDir dir("sampled_conv");
  const auto s = run_summary(
      dir, issue_homing("{integrator: euler, dt: 0.01, duration: 20}", "{period: 0.15, delay: 1}"));
  EXPECT_EQ(s["prediction"]["verdict"], "stable");
  EXPECT_EQ(s["status"], "converged");
  EXPECT_EQ(s["steps"].get<long>() % 15, 0) << s["steps"];
}

// Every (period, delay) cell of a sweep: converged in every trial where T |alpha| is below the
// closed-form bound by more than 10 %, never converged (diverged, |x| > 1e3) above it by more.
TEST(SampledConvergenceCli, ASweepOverThePeriodAgreesWithTheClosedFormAwayFromTheBoundary) {
  TempDir dir("sampled_conv");
  write_file(dir / "s.yaml", issue_homing("{integrator: euler, dt: 0.01, duration: 40, diverged_above: 1000}",
                                          "{period: 0.1, delay: 0}"));
  const auto r = run_dcoupling({"sweep", (dir / "s.yaml").string(), "--vary", "control.period=0.05:0.6:0.05",
                                "--vary", "control.delay=0:2:1", "--trials", "2", "--figures", "none",
                                "--out", (dir / "roa").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = csv_rows(read_file(dir / "roa" / "roa.csv"));
  ASSERT_EQ(rows.size(), 1u + 12 * 3);
  ASSERT_EQ(rows[0][0], "control.period");
  ASSERT_EQ(rows[0][1], "control.delay");
  ASSERT_EQ(rows[0][3], "converged");
  ASSERT_EQ(rows[0][4], "diverged");
  const double alpha = 5.0;
  int stable_cells = 0, unstable_cells = 0;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const double T = std::stod(rows[i][0]);
    const int d = std::stoi(rows[i][1]);
    const int trials = std::stoi(rows[i][2]), converged = std::stoi(rows[i][3]),
              diverged = std::stoi(rows[i][4]);
    const double ratio = T * alpha / (2.0 * std::sin(kPi / (2.0 * (2.0 * d + 1.0))));
    if (ratio < 0.9) {
      ++stable_cells;
      EXPECT_EQ(converged, trials) << "T " << T << " d " << d;
    } else if (ratio > 1.1) {
      ++unstable_cells;
      EXPECT_EQ(converged, 0) << "T " << T << " d " << d;
      EXPECT_EQ(diverged, trials) << "T " << T << " d " << d;
    }
  }
  EXPECT_EQ(stable_cells, 7 + 3 + 2);     // d = 0: T <= 0.35; d = 1: T <= 0.15; d = 2: T = 0.05, 0.1 (0.81)
  EXPECT_EQ(unstable_cells, 4 + 8 + 10);  // d = 0: T >= 0.45; d = 1: T >= 0.25; d = 2: T >= 0.15
}
