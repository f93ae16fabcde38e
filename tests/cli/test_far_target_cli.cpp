// A homing target or waypoint whose equilibrium lies beyond simulation.diverged_above is
// refused like a start there (it would be called diverged at once): exit 2, file:line:column of the target,
// and nothing written; one just inside the ball is accepted.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "cli_harness.hpp"

using namespace dcoupling::testing;
namespace fs = std::filesystem;

namespace {

std::string homing_with(const std::string& agents, const std::string& anchor_error = "") {
  return "task: homing\nanchors: [[-5, -5], [5, -5], [0, 5]]\ncontroller: {gain: -5}\n" + anchor_error +
         "agents:\n" + agents + "simulation: {dt: 0.01, duration: 1}\n";
}

}  // namespace

TEST(FarTargetCli, ATargetOrWaypointBeyondDivergedAboveIsRefusedAndLocated) {
  struct Case {
    std::string yaml, location, got;
  };
  const Case cases[] = {
      {homing_with("  - {start: [1, 1], target: [2.0e6, 0]}\n"), "s.yaml:5:29:", "|x*| = 2e+06"},
      {homing_with("  - {start: [1, 1]}\n  - start: [0, 0]\n    waypoints:\n      - {t: 0, target: [1, 1]}\n"
                   "      - {t: 1, target: [0, 1.0e7]}\n"),
       "s.yaml:9:24:", "|x*| = 1e+07"},
      // Anchor error scales the equilibrium: x* = T^-T (x_eq - c_T), here 4 x_eq, beyond 1e6.
      {homing_with("  - {start: [1, 1], target: [3.0e5, 0]}\n",
                   "anchor_error: {matrix: [[0.25, 0], [0, 0.25]]}\n"),
       "s.yaml:6:29:", "|x*| = 1200000"},
  };
  for (const Case& c : cases) {
    TempDir dir("far_target");
    write_file(dir / "s.yaml", c.yaml);
    for (const char* verb : {"run", "check"}) {
      const auto r = std::string(verb) == "run"
                         ? run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "out").string()})
                         : run_dcoupling({"check", (dir / "s.yaml").string()});
      EXPECT_EQ(r.exit_code, 2) << verb << "\n" << c.yaml;
      EXPECT_NE(r.err.find(c.location), std::string::npos) << r.err;
      EXPECT_NE(r.err.find("simulation.diverged_above = 1e+06"), std::string::npos) << r.err;
      EXPECT_NE(r.err.find(c.got), std::string::npos) << r.err;
      EXPECT_FALSE(fs::exists(dir / "out"));
    }
  }
  TempDir dir("far_target");
  write_file(dir / "s.yaml", homing_with("  - {start: [1, 1], target: [9.0e5, 0]}\n"));
  EXPECT_EQ(run_dcoupling({"check", (dir / "s.yaml").string()}).exit_code, 0);
}
