// Outputs that scale and never mislead, through the real binary: figures in
// every format or none, streamed trajectories, exact times, honest exits, strict input.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "cli_harness.hpp"
#include "dcoupling/plot/figures.hpp"

using namespace dcoupling::testing;
namespace fs = std::filesystem;

namespace {

bool has(const std::vector<std::string>& names, const std::string& name) {
  return std::find(names.begin(), names.end(), name) != names.end();
}

// The rows after the header.
std::vector<std::vector<std::string>> csv_body_rows(const std::string& csv) {
  std::vector<std::vector<std::string>> rows;
  std::stringstream lines(csv);
  std::string line;
  std::getline(lines, line);  // header
  while (std::getline(lines, line)) {
    std::vector<std::string> cells;
    std::stringstream cells_text(line);
    for (std::string c; std::getline(cells_text, c, ',');) cells.push_back(c);
    rows.push_back(cells);
  }
  return rows;
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + what.size())) ++n;
  return n;
}

std::string homing_yaml(const std::string& simulation,
                        const std::string& agents = "[{start: [3, 4]}, {start: [-6, 2]}]") {
  return "task: homing\nanchors: [[-5, -5], [5, -5], [0, 5]]\ncontroller: {gain: -5}\nagents: " + agents +
         "\nsimulation: " + simulation + "\n";
}

std::string formation_yaml(int agents, const std::string& extra = "") {
  std::string points;
  for (int k = 0; k < agents; ++k) {
    const double a = 2 * M_PI * k / agents;
    points +=
        (k ? ", [" : "[") + std::to_string(10 * std::cos(a)) + ", " + std::to_string(10 * std::sin(a)) + "]";
  }
  return "task: formation\nformation: [" + points + "]\nstart: {perturbation: 2}\ncontroller: {gain: -5}\n" +
         "simulation: {dt: 0.01, duration: 1}\n" + extra;
}

const std::vector<std::string> kImages{"error.png", "error.svg", "trajectory.png", "trajectory.svg"};

}  // namespace

// ---------- figures ----------

TEST(OutputsCli, FiguresNoneWritesDataOnly) {
  TempDir dir("fig-none");
  write_file(dir / "s.yaml", homing_yaml("{dt: 0.01, duration: 1}"));
  const auto r =
      run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "o").string(), "--figures", "none"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(list_files(dir / "o"),
            (std::vector<std::string>{"metrics.csv", "summary.json", "trajectory.csv"}));
}

TEST(OutputsCli, FiguresPngOrSvgOnly) {
  TempDir dir("fig-png");
  write_file(dir / "s.yaml", homing_yaml("{dt: 0.01, duration: 1}"));
  auto r =
      run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "o").string(), "--figures", "png"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto files = list_files(dir / "o");
  EXPECT_TRUE(has(files, "trajectory.png") && has(files, "error.png"));
  EXPECT_FALSE(has(files, "trajectory.svg") || has(files, "error.svg"));
  r = run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "o").string(), "--figures", "svg"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  files = list_files(dir / "o");
  EXPECT_TRUE(has(files, "trajectory.svg") && has(files, "error.svg"));
  EXPECT_FALSE(has(files, "trajectory.png") || has(files, "error.png")) << "the png run's images are stale";
  r = run_dcoupling({"run", (dir / "s.yaml").string(), "--figures", "jpeg"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--figures"), std::string::npos) << r.err;
}

TEST(OutputsCli, WithoutGnuplotOneWarningAndEveryDataFile) {
  TempDir dir("no-gnuplot");
  write_file(dir / "s.yaml", homing_yaml("{dt: 0.01, duration: 1}"));
  const auto r = run_dcoupling_with({"run", (dir / "s.yaml").string(), "--out", (dir / "o").string()},
                                    {"PATH=" + (dir / "empty-bin").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(count(r.err, "\n"), 1u) << r.err;
  EXPECT_NE(r.err.find("gnuplot not found"), std::string::npos) << r.err;
  const auto files = list_files(dir / "o");
  for (const char* name : {"trajectory.csv", "metrics.csv", "summary.json", "trajectory.dat", "error.dat",
                           "trajectory.gp", "error.gp"})
    EXPECT_TRUE(has(files, name)) << name;
  for (const auto& image : kImages) EXPECT_FALSE(has(files, image)) << image;
}

TEST(OutputsCli, EveryAgentDrawnInOnePassWithAColourScaleWhenMany) {
  TempDir dir("many");
  write_file(dir / "s.yaml", formation_yaml(20));
  const auto r =
      run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "o").string(), "--figures", "png"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string data = read_file(dir / "o" / "trajectory.dat");
  // One block per agent, blocks separated by two blank lines; the last column is the agent.
  EXPECT_EQ(count(data, "\n\n\n"), 20u);
  ASSERT_GT(data.size(), 6u);
  EXPECT_EQ(data.substr(data.size() - 6), " 19\n\n\n") << "agent 19's block last";
  const std::string gp = read_file(dir / "o" / "trajectory.gp");
  EXPECT_EQ(count(gp, "'trajectory.dat'"), 2 * 3u) << "paths, estimates, start; once per format";
  EXPECT_NE(gp.find("lc palette"), std::string::npos);
  EXPECT_NE(gp.find("paths (20 agents)"), std::string::npos);
  EXPECT_EQ(gp.find("agent %d"), std::string::npos) << "no per-agent legend for 20 agents";
  EXPECT_NE(gp.find("target formation"), std::string::npos);
  EXPECT_NE(gp.find("final shape"), std::string::npos);
  EXPECT_GT(read_file(dir / "o" / "trajectory.png").size(), 1000u);
}

TEST(OutputsCli, FewAgentsGetALegendEntryEachAndAnchorsTargetsEnds) {
  TempDir dir("few");
  write_file(dir / "s.yaml", homing_yaml("{dt: 0.01, duration: 1}"));
  const auto r =
      run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "o").string(), "--figures", "svg"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string gp = read_file(dir / "o" / "trajectory.gp");
  for (const char* piece : {"sprintf('agent %d', k)", "title 'anchors'", "title 'targets x_eq'",
                            "title 'end'", "title 'start'", "estimates (anchor frame)", "noenhanced"})
    EXPECT_NE(gp.find(piece), std::string::npos) << piece;
  const std::string svg = read_file(dir / "o" / "trajectory.svg");
  EXPECT_NE(svg.find("agent 1"), std::string::npos);
  EXPECT_NE(svg.find("x_eq"), std::string::npos) << "printed as typed, not as a subscript";
}

TEST(OutputsCli, GradientFigureDoesNotMentionEstimates) {
  TempDir dir("gradient");
  write_file(dir / "s.yaml", formation_yaml(4, ""));
  std::string yaml = read_file(dir / "s.yaml");
  yaml.replace(yaml.find("{gain: -5}"), 10, "{law: gradient, gain: 0.01}");
  write_file(dir / "s.yaml", yaml);
  const auto r =
      run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "o").string(), "--figures", "svg"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(dir / "o" / "trajectory.gp").find("estimate"), std::string::npos);
}

TEST(OutputsCli, RunStoppingAtStepZeroDrawsAValidFigure) {
  TempDir dir("step0");
  // Starts on its equilibrium: converged at t = 0, one sample, V = 0.
  write_file(dir / "s.yaml", homing_yaml("{dt: 0.01, duration: 1}", "[{start: [0, 0]}]"));
  const auto r = run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "o").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "") << "no gnuplot complaint";
  for (const auto& image : kImages) EXPECT_TRUE(fs::exists(dir / "o" / image)) << image;
  EXPECT_EQ(nlohmann::json::parse(read_file(dir / "o" / "summary.json"))["steps"], 0);
}

TEST(OutputsCli, ThreeDimensionalRunsGetProjections) {
  TempDir dir("3d");
  const auto r = run_dcoupling({"run", (source_dir() / "examples" / "homing_3d.yaml").string(), "--out",
                                (dir / "o").string(), "--figures", "png"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_GT(read_file(dir / "o" / "trajectory.png").size(), 1000u);
  const std::string gp = read_file(dir / "o" / "trajectory.gp");
  EXPECT_NE(gp.find("x-y projection"), std::string::npos);
  EXPECT_NE(gp.find("x-z projection"), std::string::npos);
}

TEST(OutputsCli, RerunRemovesThePreviousRunsFiles) {
  TempDir dir("stale");
  write_file(dir / "s.yaml", homing_yaml("{dt: 0.01, duration: 1}"));
  const std::string out = (dir / "o").string();
  ASSERT_EQ(run_dcoupling({"run", (dir / "s.yaml").string(), "--out", out}).exit_code, 0);
  ASSERT_TRUE(fs::exists(dir / "o" / "trajectory.png"));
  write_file(dir / "o" / "unrelated.txt", "kept");
  const auto r = run_dcoupling({"run", (dir / "s.yaml").string(), "--out", out, "--figures", "none"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(list_files(dir / "o"),
            (std::vector<std::string>{"metrics.csv", "summary.json", "trajectory.csv", "unrelated.txt"}));
}

// ---------- streamed trajectories and numbers ----------

TEST(OutputsCli, RowsInTimeOrderWithExactTimesAndNoStepPastDuration) {
  TempDir dir("times");
  write_file(dir / "s.yaml", homing_yaml("{dt: 0.03, duration: 1, converged_below: 0}"));
  const auto r =
      run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "o").string(), "--figures", "none"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = csv_body_rows(read_file(dir / "o" / "trajectory.csv"));
  ASSERT_EQ(rows.size(), 2u * 34) << "t = 0, 0.03, ..., 0.99 for two agents";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const int k = static_cast<int>(i / 2);
    EXPECT_EQ(rows[i][1], std::to_string(i % 2)) << "time order, agents in index order; row " << i;
    // Written as k dt rounded to 15 digits: parses back to k dt within 1e-15 relative.
    const double t = std::stod(rows[i][0]);
    EXPECT_NEAR(t, k * 0.03, 1e-15);
    EXPECT_LE(rows[i][0].size(), 4u) << rows[i][0];
  }
  EXPECT_EQ(rows.back()[0], "0.99");
  const auto summary = nlohmann::json::parse(read_file(dir / "o" / "summary.json"));
  EXPECT_EQ(summary["steps"], 33);
  EXPECT_EQ(summary["time"].get<double>(), 0.99);
}

TEST(OutputsCli, SevenTimesFiveHundredthsIsWrittenAsTyped) {
  TempDir dir("t035");
  write_file(dir / "s.yaml", homing_yaml("{dt: 0.05, duration: 1, converged_below: 0}", "[{start: [3, 4]}]"));
  ASSERT_EQ(
      run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "o").string(), "--figures", "none"})
          .exit_code,
      0);
  const std::string csv = read_file(dir / "o" / "trajectory.csv");
  EXPECT_NE(csv.find("\n0.35,0,"), std::string::npos);
  EXPECT_EQ(csv.find("0.35000000000000003"), std::string::npos);
  EXPECT_NE(read_file(dir / "o" / "metrics.csv").find("\n0.35,0,"), std::string::npos);
}

TEST(OutputsCli, RecordEveryThinsTheRowsAndKeepsTheFinalState) {
  TempDir dir("every");
  write_file(dir / "s.yaml", homing_yaml("{dt: 0.01, duration: 1, converged_below: 0, record_every: 10}",
                                         "[{start: [3, 4]}]"));
  ASSERT_EQ(
      run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "o").string(), "--figures", "none"})
          .exit_code,
      0);
  const auto rows = csv_body_rows(read_file(dir / "o" / "trajectory.csv"));
  ASSERT_EQ(rows.size(), 11u);  // steps 0, 10, ..., 90, then the final state at 100
  EXPECT_EQ(rows[1][0], "0.1");
  EXPECT_EQ(rows.back()[0], "1");
}

TEST(OutputsCli, LargeOutputIsAnnouncedBeforeTheRun) {
  TempDir dir("large");
  // 5e7 steps would write many GB; the agent starts converged, so the run itself is instant.
  write_file(dir / "s.yaml",
             homing_yaml("{dt: 1.0e-7, duration: 5, converged_below: 1.0e9}", "[{start: [3, 4]}]"));
  const auto r =
      run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "o").string(), "--figures", "none"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("GB"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("record_every"), std::string::npos) << r.err;
}

TEST(OutputsCli, NonFiniteValuesAreRefusedOrNeverWritten) {
  TempDir dir("nonfinite");
  write_file(dir / "huge.yaml", homing_yaml("{dt: 0.01, duration: 1}", "[{start: [1.0e308, 1]}]"));
  auto r = run_dcoupling({"run", (dir / "huge.yaml").string(), "--out", (dir / "o1").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("huge.yaml:4:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("diverged_above"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "o1"));

  std::string yaml = formation_yaml(4);
  yaml.replace(yaml.find("{gain: -5}"), 10, "{gain: -1.0e300}");
  write_file(dir / "gain.yaml", yaml);
  r = run_dcoupling(
      {"run", (dir / "gain.yaml").string(), "--out", (dir / "o2").string(), "--figures", "none"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* name : {"trajectory.csv", "metrics.csv", "summary.json"}) {
    const std::string text = read_file(dir / "o2" / name);
    for (const char* bad : {"inf", "nan", "null"})
      EXPECT_EQ(text.find(bad), std::string::npos) << name << ": " << bad;
  }
  EXPECT_EQ(nlohmann::json::parse(read_file(dir / "o2" / "summary.json"))["status"], "diverged");
}

// ---------- exits ----------

TEST(OutputsCli, AFailedWriteToStandardOutputExitsOne) {
  const std::string scenario = (source_dir() / "examples" / "homing.yaml").string();
  TempDir dir("full");
  for (const auto& args : std::vector<std::vector<std::string>>{
           {"export", scenario},
           {"check", scenario},
           {"run", scenario, "--out", (dir / "o").string(), "--figures", "none"}}) {
    const auto r = run_dcoupling_with(args, {}, "/dev/full");
    EXPECT_EQ(r.exit_code, 1) << args[0] << ": " << r.err;
    EXPECT_EQ(count(r.err, "error:"), 1u) << r.err;  // one message (export also notes its accuracy)
    EXPECT_NE(r.err.find("error: cannot write to standard output"), std::string::npos) << r.err;
  }
}

TEST(OutputsCli, SigtermAndSigintLeaveNoPartialFiles) {
  for (const int signal_number : {SIGTERM, SIGINT}) {
    TempDir dir("signal");
    write_file(dir / "s.yaml",
               homing_yaml("{dt: 1.0e-5, duration: 100, converged_below: 0}", "[{start: [3, 4]}]"));
    const int pid =
        spawn_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "o").string()}, dir.path());
    // Wait until the staged trajectory exists, then interrupt.
    bool staged = false;
    for (int i = 0; i < 600 && !staged; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      staged = fs::exists(dir / "o" / ".dcoupling" / "staging" / "trajectory.csv");
    }
    ASSERT_TRUE(staged);
    ::kill(pid, signal_number);
    EXPECT_EQ(wait_dcoupling(pid), 128 + signal_number);
    // The folder did not exist before: it does not after (no lock, no staging, nothing).
    EXPECT_FALSE(fs::exists(dir / "o")) << "signal " << signal_number;
  }
}

// ---------- input strictness ----------

TEST(OutputsCli, DuplicateKeysAreRefusedAtTheDuplicate) {
  TempDir dir("dup");
  write_file(dir / "s.yaml", homing_yaml("{dt: 0.01, duration: 1}") + "seed: 3\nseed: 4\n");
  const auto r = run_dcoupling({"check", (dir / "s.yaml").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("s.yaml:7:1: seed: duplicate key (first given at line 6)"), std::string::npos)
      << r.err;
}

TEST(OutputsCli, SeedMustBeANonNegativeInteger) {
  TempDir dir("seed");
  write_file(dir / "s.yaml", homing_yaml("{dt: 0.01, duration: 1}") + "seed: '5'\n");
  auto r = run_dcoupling({"check", (dir / "s.yaml").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("s.yaml:6:7: seed: expected an integer >= 0 (without quotes)"), std::string::npos)
      << r.err;
  for (const char* seed : {"-1", "18446744073709551616", "5x"}) {
    r = run_dcoupling({"reproduce", "--quick", "--out", (dir / "r").string(), "--seed", seed});
    EXPECT_EQ(r.exit_code, 2) << seed;
    EXPECT_NE(r.err.find("--seed"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "r"));
  }
}

TEST(OutputsCli, NoiseMagnitudeNeedsAModel) {
  TempDir dir("noise");
  for (const char* noise : {"{model: none, magnitude: 0.3}", "{magnitude: 0.3}"}) {
    write_file(dir / "s.yaml", homing_yaml("{dt: 0.01, duration: 1}") + "noise: " + noise + "\n");
    const auto r = run_dcoupling({"check", (dir / "s.yaml").string()});
    EXPECT_EQ(r.exit_code, 2) << noise;
    EXPECT_NE(r.err.find("noise.magnitude"), std::string::npos) << r.err;
  }
  for (const char* noise : {"{}", "", "{model: none}"}) {  // documented default: none
    write_file(dir / "s.yaml", homing_yaml("{dt: 0.01, duration: 1}") + "noise: " + noise + "\n");
    const auto r = run_dcoupling({"check", (dir / "s.yaml").string()});
    EXPECT_EQ(r.exit_code, 0) << noise << ": " << r.err;
  }
}

TEST(OutputsCli, DirectoriesBinaryFilesAndUnknownVerbs) {
  TempDir dir("odd");
  auto r = run_dcoupling({"check", dir.path().string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("expected a file, got a directory"), std::string::npos) << r.err;

  write_file(dir / "bin.yaml", std::string("task: homing\nanch\0rs: [1]\n", 26));
  r = run_dcoupling({"check", (dir / "bin.yaml").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bin.yaml:2:5: not a text file"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\0'), std::string::npos);

  r = run_dcoupling({"frobnicate"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown command 'frobnicate'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("run, check"), std::string::npos) << r.err;
}

TEST(OutputsCli, SweepRefusesNegativePerturbationsAndShowsItsDefaults) {
  const std::string scenario = (source_dir() / "examples" / "homing.yaml").string();
  auto r = run_dcoupling({"sweep", scenario, "--perturbations", "-1:1:0.5", "--trials", "1"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--perturbations: expected sizes >= 0"), std::string::npos) << r.err;
  r = run_dcoupling({"sweep", scenario, "--rotations", "0:90:-5"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("'0:90:-5'"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("5.000000"), std::string::npos) << r.err;
  r = run_dcoupling({"sweep", "--help"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("=100"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--figures"), std::string::npos) << r.out;
}

TEST(OutputsCli, HomingSummaryCarriesNoiseAndGainAndEndsWithANewline) {
  TempDir dir("summary");
  const auto r = run_dcoupling({"run", (source_dir() / "examples" / "homing.yaml").string(), "--out",
                                (dir / "o").string(), "--figures", "none"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string text = read_file(dir / "o" / "summary.json");
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n');
  const auto summary = nlohmann::json::parse(text);
  EXPECT_EQ(summary["noise"]["model"], "uniform");
  EXPECT_EQ(summary["noise"]["magnitude"], 0.1);
  EXPECT_EQ(summary["controller"]["gain"], nlohmann::json::parse("[[-5, 0], [0, -5]]"));
}

TEST(OutputsCli, LocateRefusesAHeightThatOverflows) {
  TempDir dir("height");
  write_file(dir / "anchors.csv", "id,x,y,z\n0,0,0,0\n1,5,0,0\n2,0,5,0\n");
  write_file(dir / "ranges.csv", "epoch,tag,anchor,range\n");
  const auto r = run_dcoupling({"locate", "--anchors", (dir / "anchors.csv").string(), "--ranges",
                                (dir / "ranges.csv").string(), "--height", "1e300"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--height"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("1e6"), std::string::npos) << r.err;
}

TEST(OutputsCli, ReproduceWithoutFiguresSaysSoInTheReport) {
  TempDir dir("repro-none");
  const auto r = run_dcoupling({"reproduce", "--quick", "--figures", "none", "--out", (dir / "r").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string md = read_file(dir / "r" / "report.md");
  EXPECT_EQ(md.find("!["), std::string::npos) << "no links to images that do not exist";
  EXPECT_NE(md.find("Figure not drawn (--figures none)"), std::string::npos);
  const auto report = nlohmann::json::parse(read_file(dir / "r" / "report.json"));
  for (const auto& e : report["experiments"])
    for (const auto& f : e["figures"]) EXPECT_FALSE(f["drawn"].get<bool>()) << f["file"];
  for (const auto& entry : fs::recursive_directory_iterator(dir / "r")) {
    const auto ext = entry.path().extension();
    EXPECT_TRUE(ext != ".png" && ext != ".svg" && ext != ".gp") << entry.path();
  }
}

TEST(OutputsCli, ReproduceRerunHoldsOnlyTheNewRunsFiles) {
  TempDir dir("repro-rerun");
  auto tree = [](const fs::path& root) {
    std::vector<std::string> names;
    for (const auto& entry : fs::recursive_directory_iterator(root))
      names.push_back(fs::relative(entry.path(), root).string());
    std::sort(names.begin(), names.end());
    return names;
  };
  auto reproduce = [&](const std::string& figures, const std::string& out) {
    const auto r =
        run_dcoupling({"reproduce", "--quick", "--figures", figures, "--out", (dir / out).string(), "-q"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
  };
  reproduce("svg", "r");
  const auto with_images = tree(dir / "r");
  reproduce("none", "r");
  reproduce("none", "fresh");
  EXPECT_EQ(tree(dir / "r"), tree(dir / "fresh")) << "the svg run's files must not survive the rerun";
  EXPECT_GT(with_images.size(), tree(dir / "fresh").size())
      << "the svg run drew no figure: nothing was checked";
}

// report.html and the experiments' pages join the one commit: were they written after it, a
// kill between the two would leave the previous run's pages beside the new data.
TEST(OutputsCli, ReproduceCommitsEveryFileItWritesPagesIncluded) {
  TempDir dir("repro-manifest");
  const fs::path out = dir / "r";
  const auto r = run_dcoupling({"reproduce", "--quick", "--figures", "none", "--out", out.string(), "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::vector<std::string> in_folder, in_manifest;
  for (auto it = fs::recursive_directory_iterator(out); it != fs::recursive_directory_iterator(); ++it) {
    if (it->path().filename() == ".dcoupling") {
      it.disable_recursion_pending();
      continue;
    }
    if (it->is_regular_file()) in_folder.push_back(fs::relative(it->path(), out).generic_string());
  }
  std::stringstream manifest(read_file(out / ".dcoupling" / "manifest"));
  for (std::string line; std::getline(manifest, line);)
    if (!line.empty() && line[0] != '#') in_manifest.push_back(line);
  std::sort(in_folder.begin(), in_folder.end());
  std::sort(in_manifest.begin(), in_manifest.end());
  EXPECT_EQ(in_manifest, in_folder);
  EXPECT_TRUE(std::count(in_manifest.begin(), in_manifest.end(), "report.html"));
  EXPECT_TRUE(std::count(in_manifest.begin(), in_manifest.end(), "4-formation/view.html"));
}

TEST(OutputsCli, FigureDataIsThinnedToABoundKeepingTheFirstAndLastSample) {
  TempDir dir("thin");
  write_file(dir / "s.yaml",
             homing_yaml("{dt: 1.0e-4, duration: 5, converged_below: 0}", "[{start: [3, 4]}]"));
  const auto r =
      run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "o").string(), "--figures", "png"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(csv_body_rows(read_file(dir / "o" / "trajectory.csv")).size(), 50001u) << "the CSV keeps every step";
  std::stringstream lines(read_file(dir / "o" / "error.dat"));
  std::vector<double> t;
  for (std::string line; std::getline(lines, line);)
    if (!line.empty()) t.push_back(std::stod(line.substr(0, line.find(' '))));
  ASSERT_GE(t.size(), 1000u);
  EXPECT_LE(t.size(), 20001u);
  EXPECT_EQ(t.front(), 0.0);
  EXPECT_EQ(t.back(), 5.0);
  // Evenly thinned: every kept sample is the same number of steps after the previous one.
  const double stride = t[1] - t[0];
  for (std::size_t i = 1; i + 1 < t.size(); ++i) EXPECT_NEAR(t[i] - t[i - 1], stride, 1e-9) << i;
}

// Many agents: the figure's data stays within its total budget (every block thinned alike,
// first and last sample kept), while trajectory.csv keeps every step of every agent.
TEST(OutputsCli, ManyAgentsShareTheFigureBudget) {
  TempDir dir("many");
  constexpr int kAgents = 40, kSteps = 4000;
  std::string formation = "[";
  for (int k = 0; k < kAgents; ++k)
    formation += (k ? ", [" : "[") + std::to_string(10.0 * std::cos(6.283185307179586 * k / kAgents)) + ", " +
                 std::to_string(10.0 * std::sin(6.283185307179586 * k / kAgents)) + "]";
  formation += "]";
  write_file(dir / "s.yaml", "task: formation\nformation: " + formation +
                                 "\nstart: {perturbation: 1}\ncontroller: {gain: -1}\nnoise: {model: none}\n"
                                 "simulation: {dt: 0.001, duration: 4, converged_below: 0}\n");
  const auto r =
      run_dcoupling({"run", (dir / "s.yaml").string(), "--out", (dir / "o").string(), "--figures", "png"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(csv_body_rows(read_file(dir / "o" / "trajectory.csv")).size(), (kSteps + 1u) * kAgents);
  // trajectory.dat: x y x~ y~ agent per row (4 values), blocks separated by two blank lines.
  std::stringstream lines(read_file(dir / "o" / "trajectory.dat"));
  std::vector<std::vector<double>> per_agent(kAgents);
  std::size_t rows = 0;
  int block = -1;
  for (std::string line; std::getline(lines, line);) {
    if (line.empty()) continue;
    std::stringstream fields(line);
    std::vector<double> v;
    for (double x; fields >> x;) v.push_back(x);
    ASSERT_EQ(v.size(), 5u) << line;
    block = static_cast<int>(v[4]);
    ASSERT_GE(block, 0);
    ASSERT_LT(block, kAgents);
    per_agent[static_cast<std::size_t>(block)].push_back(v[0]);
    ++rows;
  }
  EXPECT_LE(rows * 4, dcoupling::plot::kFigureValueBudget + 4u * kAgents) << rows << " rows";
  EXPECT_GE(rows * 4, dcoupling::plot::kFigureValueBudget / 4) << "thinned far below the budget";
  for (const auto& agent : per_agent) EXPECT_GE(agent.size(), 1000u);
}

TEST(OutputsCli, NearDuplicateAnchorsArePrintedAsGiven) {
  TempDir dir("near");
  write_file(dir / "s.yaml",
             "task: homing\nanchors: [[0, 0], [1.0e-12, 0], [5, 0], [0, 5]]\ncontroller: {gain: -5}\n"
             "agents: [{start: [1, 1]}]\n");
  const auto r = run_dcoupling({"check", (dir / "s.yaml").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[0, 0] and [1e-12, 0], closer than the tolerance"), std::string::npos) << r.err;
}
