// noise.dropout and noise.outliers through the real binary: run and check for homing and
// both formation laws, the prediction's scope, byte-identical sweeps for any thread count,
// `dropout: 0` changing no byte, located errors for bad keys, and export's refusal.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "cli_harness.hpp"

using namespace dcoupling::testing;
namespace fs = std::filesystem;

namespace {

const std::string kHoming =
    "task: homing\n"
    "anchors: [[-5, -5], [5, -5], [0, 5], [4, 4]]\n"
    "controller: {gain: -5}\n"
    "agents:\n  - {start: [3, 1]}\n  - {start: [-2, 4]}\n"
    "seed: 5\n"
    "simulation: {dt: 0.01, duration: 3}\n";

std::string formation(const std::string& law) {
  return "task: formation\n"
         "formation: [[-5, -5], [5, -5], [5, 5], [-5, 5], [0, 7]]\n"
         "start: {perturbation: 0.5}\n"
         "controller: {law: " +
         law + ", gain: " + (law == "gradient" ? "0.02" : "-2") +
         "}\n"
         "seed: 3\n"
         "simulation: {dt: 0.01, duration: 3}\n";
}

const std::string kFaults =
    "noise: {model: uniform, magnitude: 0.05, dropout: 0.1, outliers: {probability: 0.05, magnitude: [0.5, "
    "3.0]}}\n";

}  // namespace

TEST(RangeFaultsCli, RunWritesTheFaultsAndThePredictionsScope) {
  for (const std::string& base : {kHoming, formation("distance-coupled"), formation("gradient")}) {
    SCOPED_TRACE(base.substr(0, 40));
    TempDir dir("faults");
    write_file(dir / "s.yaml", base + kFaults);
    const auto r = run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "out").string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto summary = nlohmann::json::parse(read_file(dir / "out/summary.json"));
    EXPECT_EQ(summary["noise"]["dropout"], 0.1);
    EXPECT_EQ(summary["noise"]["outliers"]["probability"], 0.05);
    EXPECT_EQ(summary["noise"]["outliers"]["magnitude"], nlohmann::json::array({0.5, 3.0}));
    if (summary.contains("prediction")) {
      EXPECT_EQ(summary["prediction"]["kind"], "continuous");
      EXPECT_NE(summary["prediction"]["scope"].get<std::string>().find("noise-free loop"), std::string::npos);
    }
    const auto check = run_dcoupling({"check", (dir / "s.yaml").string()});
    ASSERT_EQ(check.exit_code, 0) << check.err;
    EXPECT_NE(check.out.find("range faults: dropout 0.1 outliers 0.05 of +U[0.5, 3]"), std::string::npos)
        << check.out;
    const auto json = run_dcoupling({"check", (dir / "s.yaml").string(), "--json"});
    ASSERT_EQ(json.exit_code, 0) << json.err;
    const auto parsed = nlohmann::json::parse(json.out);
    if (parsed.contains("prediction")) EXPECT_TRUE(parsed["prediction"].contains("scope")) << json.out;
  }
}

// `dropout: 0` and no outliers draw nothing: every output byte equals the run without the keys.
TEST(RangeFaultsCli, ZeroDropoutChangesNoByte) {
  for (const std::string& base : {kHoming, formation("distance-coupled"), formation("gradient")}) {
    TempDir dir("faults");
    write_file(dir / "a.yaml", base + "noise: {model: gaussian, magnitude: 0.1}\n");
    write_file(dir / "b.yaml", base + "noise: {model: gaussian, magnitude: 0.1, dropout: 0}\n");
    ASSERT_EQ(run_dcoupling({"run", (dir / "a.yaml").string(), "--out", (dir / "a").string()}).exit_code, 0);
    ASSERT_EQ(run_dcoupling({"run", (dir / "b.yaml").string(), "--out", (dir / "b").string()}).exit_code, 0);
    for (const char* file : {"trajectory.csv", "metrics.csv"})
      EXPECT_EQ(read_file(dir / "a" / file), read_file(dir / "b" / file)) << file;
    std::string a = read_file(dir / "a/summary.json"), b = read_file(dir / "b/summary.json");
    a.replace(a.find("a.yaml"), 6, "b.yaml");
    EXPECT_EQ(a, b);
  }
}

TEST(RangeFaultsCli, SweepWithDropoutsIsByteIdenticalForOneAndTwoThreads) {
  TempDir dir("faults");
  write_file(dir / "s.yaml", kHoming + "noise: {model: uniform, magnitude: 0.2, dropout: 0.3}\n");
  write_file(dir / "f.yaml", formation("distance-coupled") + "noise: {dropout: 0.2}\n");
  for (const char* name : {"s.yaml", "f.yaml"}) {
    const std::string scenario = (dir / name).string();
    std::vector<std::string> args{"sweep", scenario, "--rotations", "0:180:60", "--trials", "4"};
    auto one = args, two = args;
    one.insert(one.end(), {"--threads", "1", "--out", (dir / (std::string(name) + "1")).string()});
    two.insert(two.end(), {"--threads", "2", "--out", (dir / (std::string(name) + "2")).string()});
    const auto r1 = run_dcoupling(one), r2 = run_dcoupling(two);
    ASSERT_EQ(r1.exit_code, 0) << r1.err;
    ASSERT_EQ(r2.exit_code, 0) << r2.err;
    const std::string csv = read_file(dir / (std::string(name) + "1") / "roa.csv");
    EXPECT_EQ(csv, read_file(dir / (std::string(name) + "2") / "roa.csv")) << name;
    EXPECT_GT(std::count(csv.begin(), csv.end(), '\n'), 3) << csv;
  }
}

TEST(RangeFaultsCli, BadKeysAreLocated) {
  struct Case {
    std::string noise, key, fragment;
  };
  const std::vector<Case> cases = {
      {"noise: {dropout: 1}\n", "noise.dropout", "expected a probability in [0, 1), got 1"},
      {"noise: {dropout: -0.1}\n", "noise.dropout", "expected a probability in [0, 1), got -0.1"},
      {"noise: {dropout: often}\n", "noise.dropout", "expected a number, got 'often'"},
      {"noise: {outliers: 0.1}\n", "noise.outliers",
       "expected a mapping {probability: p, magnitude: [lo, hi]}"},
      {"noise: {outliers: {probability: 1.5, magnitude: [0, 1]}}\n", "noise.outliers.probability",
       "expected a probability in [0, 1], got 1.5"},
      {"noise: {outliers: {probability: 0.1}}\n", "noise.outliers.magnitude", "magnitude"},
      {"noise: {outliers: {probability: 0.1, magnitude: [3, 1]}}\n", "noise.outliers.magnitude[1]",
       "expected hi >= lo = 3, got 1"},
      {"noise: {outliers: {probability: 0.1, magnitude: [-1, 1]}}\n", "noise.outliers.magnitude[0]",
       "expected a number >= 0, got -1"},
      {"noise: {outliers: {probability: 0.1, magnitude: [1]}}\n", "noise.outliers.magnitude", "[lo, hi]"},
      {"noise: {outliers: {probability: 0.1, magnitude: [0, 1], shape: nlos}}\n", "noise.outliers.shape",
       "shape"},
  };
  for (const std::string& base : {kHoming, formation("distance-coupled")}) {
    const int line = static_cast<int>(std::count(base.begin(), base.end(), '\n')) + 1;
    for (const auto& c : cases) {
      SCOPED_TRACE(c.noise);
      TempDir dir("faults");
      const fs::path scenario = dir / "bad.yaml";
      write_file(scenario, base + c.noise);
      for (const char* verb : {"run", "check"}) {
        std::vector<std::string> args{verb, scenario.string()};
        if (std::string(verb) == "run") args.insert(args.end(), {"--out", (dir / "out").string()});
        const auto r = run_dcoupling(args);
        EXPECT_EQ(r.exit_code, 2) << r.err;
        EXPECT_NE(r.err.find(scenario.string() + ":" + std::to_string(line) + ":"), std::string::npos)
            << r.err;
        EXPECT_NE(r.err.find(": " + c.key + ": "), std::string::npos) << r.err;
        EXPECT_NE(r.err.find(c.fragment), std::string::npos) << r.err;
        EXPECT_FALSE(fs::exists(dir / "out"));
      }
    }
  }
}

// The header's weights need every range: export refuses dropouts by name; outliers are the
// world's and export as before.
TEST(RangeFaultsCli, ExportRefusesDropoutsAndKeepsOutliers) {
  TempDir dir("faults");
  write_file(dir / "d.yaml", kHoming + "noise: {dropout: 0.1}\n");
  write_file(dir / "o.yaml", kHoming + "noise: {outliers: {probability: 0.1, magnitude: [0.5, 1]}}\n");
  const auto refused = run_dcoupling({"export", (dir / "d.yaml").string(), "--out", (dir / "d.h").string()});
  EXPECT_EQ(refused.exit_code, 2) << refused.err;
  EXPECT_NE(refused.err.find("noise.dropout: "), std::string::npos) << refused.err;
  EXPECT_NE(refused.err.find("no restricted estimate or command hold for dropouts"), std::string::npos)
      << refused.err;
  EXPECT_FALSE(fs::exists(dir / "d.h"));
  const auto kept = run_dcoupling({"export", (dir / "o.yaml").string(), "--out", (dir / "o.h").string()});
  EXPECT_EQ(kept.exit_code, 0) << kept.err;
  EXPECT_TRUE(fs::exists(dir / "o.h"));
}
