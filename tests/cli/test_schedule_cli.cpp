// Time-varying targets through the real binary: agents[].waypoints and formation_schedule in
// run (summary: waypoints, the target in force, W to the shape in force), check (the schedule
// and the prediction for the last target), located errors for bad schedules, and the
// refusals of sweep and export.
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_harness.hpp"

using namespace dcoupling::testing;
namespace fs = std::filesystem;

namespace {

const std::string kHomingHead =
    "task: homing\n"
    "anchors: [[-5, -5], [5, -5], [0, 5]]\n"
    "controller: {gain: -5}\n"
    "simulation: {dt: 0.01, duration: 4}\n"
    "agents:\n";

const std::string kFormationTail =
    "start: {perturbation: 1}\n"
    "controller: {law: distance-coupled, gain: -5}\n"
    "seed: 2\n"
    "simulation: {dt: 0.01, duration: 8, converged_below: 1.0e-6}\n";

// metrics.csv rows (t, agent?, value) as numbers: column `value_column` at time t.
double value_at(const std::string& csv, double t, int value_column) {
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::istringstream row(line);
    std::string cell;
    while (std::getline(row, cell, ',')) v.push_back(std::stod(cell));
    if (std::abs(v[0] - t) < 1e-9) return v[static_cast<std::size_t>(value_column)];
  }
  return -1.0;
}

}  // namespace

TEST(ScheduleCli, ExamplesRunAndReportTheTargetInForce) {
  TempDir dir("schedule");
  const auto homing = run_dcoupling({"run", (source_dir() / "examples/homing_waypoints.yaml").string(),
                                     "--out", (dir / "h").string(), "--figures", "none"});
  ASSERT_EQ(homing.exit_code, 0) << homing.err;
  const auto h = nlohmann::json::parse(read_file(dir / "h/summary.json"));
  const auto& a0 = h["agents"][0];
  ASSERT_EQ(a0["waypoints"].size(), 3u);
  EXPECT_EQ(a0["waypoints"][1]["t"], 2.0);
  EXPECT_EQ(a0["in_force"]["waypoint"], 2);
  EXPECT_EQ(a0["target"], nlohmann::json::array({-1.0, 2.0}));  // the last waypoint's
  EXPECT_EQ(a0["status"], "converged");
  EXPECT_LT(a0["final_V"].get<double>(), 1e-9);
  EXPECT_NEAR(a0["final"][0].get<double>(), -1.0, 1e-4);
  EXPECT_NE(h["prediction"]["target"].get<std::string>().find("last waypoint"), std::string::npos);
  EXPECT_FALSE(h["agents"][1].contains("waypoints"));
  // V jumps at the switch to waypoint 1 (t = 2): agent 0 had settled on [0, 0], now |x - [2, 1]|^2 = 5.
  const std::string metrics = read_file(dir / "h/metrics.csv");
  EXPECT_LT(value_at(metrics, 1.99, 2), 1e-6) << metrics.substr(0, 200);
  EXPECT_NEAR(value_at(metrics, 2.0, 2), 5.0, 1e-3);

  const auto formation = run_dcoupling({"run", (source_dir() / "examples/formation_schedule.yaml").string(),
                                        "--out", (dir / "f").string(), "--figures", "none"});
  ASSERT_EQ(formation.exit_code, 0) << formation.err;
  const auto f = nlohmann::json::parse(read_file(dir / "f/summary.json"));
  EXPECT_EQ(f["status"], "converged");
  EXPECT_EQ(f["shape_in_force"], 1);
  EXPECT_EQ(f["formation_schedule"].size(), 2u);
  EXPECT_EQ(f["target"], f["formation_schedule"][1]["formation"]);
  EXPECT_LT(f["final_W"].get<double>(), 1e-6);
  EXPECT_NE(f["prediction"]["target"].get<std::string>().find("last shape"), std::string::npos);
  const std::string w = read_file(dir / "f/metrics.csv");
  EXPECT_LT(value_at(w, 4.99, 1), 1e-4);  // settled on the square
  EXPECT_GT(value_at(w, 5.0, 1), 1.0);    // W to the triangle
}

TEST(ScheduleCli, CheckPrintsTheScheduleAndThePredictionForTheLastTarget) {
  const auto h = run_dcoupling({"check", (source_dir() / "examples/homing_waypoints.yaml").string()});
  ASSERT_EQ(h.exit_code, 0) << h.err;
  EXPECT_NE(h.out.find("from t = 2: target [2, 1], equilibrium [2, 1]"), std::string::npos) << h.out;
  EXPECT_NE(h.out.find("the equilibrium is that of the last waypoint"), std::string::npos) << h.out;
  EXPECT_NE(h.out.find("agent 0 equilibrium [-1, 2]"), std::string::npos) << h.out;
  const auto f = run_dcoupling({"check", (source_dir() / "examples/formation_schedule.yaml").string()});
  ASSERT_EQ(f.exit_code, 0) << f.err;
  EXPECT_NE(
      f.out.find("formation_schedule: 2 shapes, switching at t = 0 5; the prediction below is for the last "
                 "shape (t = 5)"),
      std::string::npos)
      << f.out;
  const auto json =
      run_dcoupling({"check", (source_dir() / "examples/formation_schedule.yaml").string(), "--json"});
  ASSERT_EQ(json.exit_code, 0) << json.err;
  EXPECT_NE(nlohmann::json::parse(json.out)["prediction"]["target"].get<std::string>().find("last shape"),
            std::string::npos);
}

TEST(ScheduleCli, BadSchedulesAreLocated) {
  struct Case {
    std::string scenario, key, fragment;
    int line;
  };
  const std::string wp = kHomingHead + "  - start: [1, 1]\n    waypoints:\n";
  const std::string fs_head = "task: formation\nformation_schedule:\n";
  const std::vector<Case> cases = {
      {kHomingHead + "  - {start: [1, 1], target: [0, 0], waypoints: [{t: 0, target: [1, 1]}]}\n",
       "agents[0].target", "give either 'target' or 'waypoints'", 6},
      {wp + "      - {t: 1, target: [0, 0]}\n", "agents[0].waypoints[0].t",
       "expected 0 (the first entry is in force from the start), got 1", 8},
      {wp +
           "      - {t: 0, target: [0, 0]}\n      - {t: 2, target: [1, 0]}\n      - {t: 2, target: [0, 1]}\n",
       "agents[0].waypoints[2].t",
       "expected a time after the previous entry's t = 2 (strictly increasing), got 2", 10},
      {wp + "      - {t: 0, target: [0, 0, 1]}\n", "agents[0].waypoints[0].target",
       "expected a list of 2 numbers", 8},
      {wp + "      - {t: 0}\n", "agents[0].waypoints[0].target", "the key is required", 8},
      {wp + "      - {t: 0, target: [0, 0], speed: 1}\n", "agents[0].waypoints[0].speed", "speed", 8},
      {kHomingHead + "  - {start: [1, 1], waypoints: []}\n", "agents[0].waypoints",
       "a non-empty list of waypoints", 6},
      {fs_head +
           "  - {t: 0, formation: [[0, 0], [1, 0], [0, 1]]}\n  - {t: 3, formation: [[0, 0], [2, 0]]}\n" +
           kFormationTail,
       "formation_schedule[1].formation", "expected 3 agents, as in formation_schedule[0], got 2 agents", 4},
      {fs_head +
           "  - {t: 0, formation: [[0, 0], [1, 0], [0, 1]]}\n  - {t: 3, formation: [[0, 0, 0], [2, 0, 0], "
           "[0, 2, 0]]}\n" +
           kFormationTail,
       "formation_schedule[1].formation[0]", "expected a point of 2 coordinates", 4},
      {fs_head + "  - {t: 0.5, formation: [[0, 0], [1, 0], [0, 1]]}\n" + kFormationTail,
       "formation_schedule[0].t", "expected 0", 3},
      {fs_head +
           "  - {t: 0, formation: [[0, 0], [1, 0], [0, 1]]}\n  - {t: -1, formation: [[0, 0], [2, 0], [0, "
           "2]]}\n" +
           kFormationTail,
       "formation_schedule[1].t", "strictly increasing", 4},
      {fs_head +
           "  - {t: 0, formation: [[0, 0], [1, 0], [0, 1]]}\n  - {t: 1, formation: [[0, 0], [1, 0], [2, "
           "0]]}\n" +
           kFormationTail,
       "formation_schedule[1]", "expected a valid shape (", 4},
      {"task: formation\nformation: [[0, 0], [1, 0], [0, 1]]\nformation_schedule:\n  - {t: 0, formation: "
       "[[0, 0], "
       "[1, 0], [0, 1]]}\n" +
           kFormationTail,
       "formation", "give either 'formation' or 'formation_schedule'", 2},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.scenario);
    TempDir dir("schedule");
    const fs::path scenario = dir / "bad.yaml";
    write_file(scenario, c.scenario);
    for (const char* verb : {"run", "check"}) {
      std::vector<std::string> args{verb, scenario.string()};
      if (std::string(verb) == "run") args.insert(args.end(), {"--out", (dir / "out").string()});
      const auto r = run_dcoupling(args);
      EXPECT_EQ(r.exit_code, 2) << r.err;
      EXPECT_NE(r.err.find(scenario.string() + ":" + std::to_string(c.line) + ":"), std::string::npos)
          << r.err;
      EXPECT_NE(r.err.find(": " + c.key + ": "), std::string::npos) << r.err;
      EXPECT_NE(r.err.find(c.fragment), std::string::npos) << r.err;
      EXPECT_FALSE(fs::exists(dir / "out"));
    }
  }
}

TEST(ScheduleCli, SweepAndExportRefuseATimeVaryingTargetWithALocatedMessage) {
  for (const char* example : {"homing_waypoints.yaml", "formation_schedule.yaml"}) {
    SCOPED_TRACE(example);
    TempDir dir("schedule");
    const std::string path = (source_dir() / "examples" / example).string();
    const auto sweep = run_dcoupling(
        {"sweep", path, "--rotations", "0:90:90", "--trials", "1", "--out", (dir / "sweep").string()});
    EXPECT_EQ(sweep.exit_code, 2) << sweep.err;
    EXPECT_NE(sweep.err.find(path + ":"), std::string::npos) << sweep.err;
    EXPECT_NE(sweep.err.find("a sweep's region of attraction is about one fixed equilibrium"),
              std::string::npos)
        << sweep.err;
    EXPECT_FALSE(fs::exists(dir / "sweep"));
    const auto exported = run_dcoupling({"export", path, "--out", (dir / "c.h").string()});
    EXPECT_EQ(exported.exit_code, 2) << exported.err;
    EXPECT_NE(exported.err.find(std::string(example) == "homing_waypoints.yaml" ? ": agents[0].waypoints: "
                                                                                : ": formation_schedule: "),
              std::string::npos)
        << exported.err;
    EXPECT_NE(exported.err.find("targets are constants"), std::string::npos) << exported.err;
    EXPECT_FALSE(fs::exists(dir / "c.h"));
  }
}
