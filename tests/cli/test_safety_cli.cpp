// `safety:` through the real binary: run writes summary.json's safety record, safety.csv (the
// minimum pairwise distance per recorded step) and its figure script; check says the prediction
// is local; bad keys and values are located; the unicycle, the double integrator and both
// formation laws run with it on tiny swaps.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "cli_harness.hpp"

using namespace dcoupling::testing;

namespace {

// Four robots swapping across the centre (a hair off exact symmetry, so no sidestep is needed).
const std::string kSwap =
    "task: homing\n"
    "anchors: [[-6, -6], [6, -6], [6, 6], [-6, 6]]\n"
    "controller: {gain: -1}\n"
    "agents:\n"
    "  - {start: [2, 0], target: [-2, 0.05]}\n"
    "  - {start: [-2, 0], target: [2, -0.05]}\n"
    "  - {start: [0, 2], target: [0.05, -2]}\n"
    "  - {start: [0, -2], target: [-0.05, 2]}\n"
    "noise: {model: uniform, magnitude: 0.01}\n"
    "simulation: {dt: 0.02, duration: 8, converged_below: 0.01}\n";

const std::string kSafety =
    "safety: {radius: 0.2, gamma: 5, boundary: [[-4, -4], [4, 4]], margin: auto, neighbours: 3}\n";

std::string body(const std::string& model) { return "agent_model: " + model + "\n"; }

}  // namespace

TEST(SafetyCli, RunWritesTheRecordTheMinimumDistanceAndItsFigure) {
  TempDir dir("safety");
  write_file(dir / "s.yaml", kSwap + body("{max_speed: 1}") + kSafety);
  const auto r = run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "out").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto summary = nlohmann::json::parse(read_file(dir / "out/summary.json"));
  ASSERT_TRUE(summary.contains("safety"));
  const auto& safety = summary["safety"];
  EXPECT_EQ(safety["radius"], 0.2);
  EXPECT_EQ(safety["margin_auto"], true);
  EXPECT_GT(safety["margin"].get<double>(), 0.005);  // at least half the range bound 0.01
  EXPECT_EQ(safety["collisions"], 0);
  EXPECT_EQ(safety["boundary_exits"], 0);
  EXPECT_EQ(safety["deadlocked"], 0);
  EXPECT_GT(safety["active_fraction"].get<double>(), 0.0);
  EXPECT_GE(safety["min_distance"].get<double>(), 0.4);
  EXPECT_NE(summary["prediction"]["safety"].get<std::string>().find("local"), std::string::npos);
  // safety.csv: one row per recorded step, its minimum equal to summary.json's.
  const auto rows = csv_rows(read_file(dir / "out/safety.csv"));
  ASSERT_GE(rows.size(), 2u);
  EXPECT_EQ(rows[0], (std::vector<std::string>{"t", "min_distance"}));
  double closest = INFINITY;
  for (std::size_t i = 1; i < rows.size(); ++i) closest = std::min(closest, std::stod(rows[i][1]));
  EXPECT_NEAR(closest, safety["min_distance"].get<double>(), 1e-9);
  EXPECT_EQ(rows.size() - 1, static_cast<std::size_t>(summary["steps"].get<int>()));
  // The figure's script draws the contact distance 2 radius.
  const std::string script = read_file(dir / "out/min_distance.gp");
  EXPECT_NE(script.find("first 0.4 to graph 1, first 0.4"), std::string::npos) << script;
}

TEST(SafetyCli, WithoutTheBlockNothingChanges) {
  TempDir dir("safety_off");
  write_file(dir / "s.yaml", kSwap);
  const auto r =
      run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "out").string(), "--figures", "none"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto summary = nlohmann::json::parse(read_file(dir / "out/summary.json"));
  EXPECT_FALSE(summary.contains("safety"));
  EXPECT_FALSE(std::filesystem::exists(dir / "out/safety.csv"));
}

TEST(SafetyCli, CheckSaysTheFilterMakesThePredictionLocal) {
  TempDir dir("safety_check");
  write_file(dir / "s.yaml", kSwap + kSafety);
  const auto text = run_dcoupling({"check", (dir / "s.yaml").string()});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("safety: barrier filter, radius 0.2"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("the prediction is local"), std::string::npos) << text.out;
  const auto json = run_dcoupling({"check", (dir / "s.yaml").string(), "--json"});
  ASSERT_EQ(json.exit_code, 0) << json.err;
  const auto doc = nlohmann::json::parse(json.out);
  EXPECT_EQ(doc["safety"]["radius"], 0.2);
  EXPECT_NE(doc["prediction"]["safety"].get<std::string>().find("local"), std::string::npos);
}

TEST(SafetyCli, BadKeysAndValuesAreLocated) {
  struct Case {
    std::string block, expected;
  };
  const std::vector<Case> cases = {
      {"safety: {radius: 0.2, gamma: 500}\n", "s.yaml:11:"},
      {"safety: {radius: 0.2, gamma: 500}\n", "safety.gamma: expected gamma * simulation.dt <= 1"},
      {"safety: {radius: 0.2, margin: lots}\n", "safety.margin: expected a number"},
      {"safety: {radius: 0.2, neighbors: 3}\n", "did you mean 'neighbours'?"},
      {"safety: {gamma: 5}\n", "safety.radius"},
      {"safety: {radius: 0.2, boundary: [[-1, -1], [-0.9, 1]]}\n", "safety.boundary"},
      {"safety: {radius: 0.2, deadlock: {time: -1}}\n", "safety.deadlock.time: expected a number > 0"},
      {"safety: {radius: 0.2}\nagent_model: {dynamics: double-integrator, damping: 1}\n",
       "agent_model.max_speed with a double-integrator"},
  };
  for (const auto& c : cases) {
    TempDir dir("safety_bad");
    write_file(dir / "s.yaml", kSwap + c.block);
    const auto r = run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "out").string()});
    EXPECT_EQ(r.exit_code, 2) << c.block;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << c.block << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "out/summary.json"));
  }
}

TEST(SafetyCli, EveryBodyAndBothFormationLawsRunCollisionFree) {
  const std::vector<std::string> scenarios = {
      kSwap + body("{dynamics: unicycle, offset: 0.1, max_speed: 1, max_turn_rate: 6}") + kSafety,
      kSwap + body("{dynamics: double-integrator, damping: 2, max_speed: 1}") + kSafety,
  };
  std::vector<std::string> all = scenarios;
  for (const std::string law : {"distance-coupled", "gradient"})
    all.push_back(
        "task: formation\n"
        "formation: [[1.6, 1.2], [-1.6, 1.2], [-1.6, -1.2], [1.6, -1.2], [0, 2]]\n"
        "start: {positions: [[1.6, -1.2], [-1.6, -1.2], [-1.6, 1.2], [1.6, 1.2], [0, -2]]}\n"
        "controller: {law: " +
        law + ", gain: " + (law == "gradient" ? "0.1" : "-1") +
        "}\n"
        "noise: {model: uniform, magnitude: 0.01}\n"
        "simulation: {dt: 0.02, duration: 6}\n" +
        kSafety);
  for (const auto& text : all) {
    TempDir dir("safety_body");
    write_file(dir / "s.yaml", text);
    const auto r = run_dcoupling(
        {"run", (dir / "s.yaml").string(), "--out", (dir / "out").string(), "--figures", "none"});
    ASSERT_EQ(r.exit_code, 0) << text << r.err;
    const auto summary = nlohmann::json::parse(read_file(dir / "out/summary.json"));
    EXPECT_EQ(summary["safety"]["collisions"], 0) << text;
    EXPECT_GE(summary["safety"]["min_distance"].get<double>(), 0.4) << text;
  }
}
