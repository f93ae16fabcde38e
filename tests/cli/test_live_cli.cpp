// `dcoupling live` and `dcoupling plant` through the real binary: the lockstep loop is `run`'s
// byte for byte (spawned, over two FIFOs, over UDP loopback), the line protocol's faults, the
// signals and the watchdog. Every socket is on 127.0.0.1.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli_harness.hpp"

using namespace dcoupling::testing;
namespace fs = std::filesystem;

namespace {

// RK4 (four epochs per step), Gaussian noise, NLOS outliers and dropouts, a rotated anchor
// frame, two agents: every path of the loop the plant replaces.
const char* kFaulty = R"(task: homing
anchors: [[-5, -5], [5, -5], [0, 5], [4, 4]]
anchor_error: {rotation: 10, translation: [0.5, 0.2]}
controller: {gain: -5, pairs: all}
agents:
  - {start: [3, 4], target: [0, 0]}
  - {start: [-6, 2], target: [1, -1]}
noise: {model: gaussian, magnitude: 0.05, dropout: 0.2, outliers: {probability: 0.05, magnitude: [0.5, 2]}}
seed: 3
simulation: {integrator: rk4, dt: 0.01, duration: 1.5}
)";

// A body with state (double integrator), waypoints switching mid-run, uniform noise.
const char* kWaypoints = R"(task: homing
anchors: [[-5, -5], [5, -5], [0, 5]]
controller: {gain: -3, pairs: all}
agent_model: {dynamics: double-integrator, damping: 2}
agents:
  - start: [3, 4]
    waypoints:
      - {t: 0, target: [0, 0]}
      - {t: 0.5, target: [2, 1]}
noise: {model: uniform, magnitude: 0.02}
seed: 5
simulation: {integrator: euler, dt: 0.01, duration: 1}
)";

// Sampled data with a delay: the plant holds and delays (as run's loop), live answers each sample.
const char* kSampled = R"(task: homing
anchors: [[-5, -5], [5, -5], [0, 5]]
controller: {gain: -5, pairs: all}
agents:
  - {start: [3, 4], target: [0, 0]}
  - {start: [-6, 2], target: [1, -1]}
noise: {model: uniform, magnitude: 0.05, dropout: 0.1}
seed: 4
simulation: {integrator: euler, dt: 0.01, duration: 1}
control: {period: 0.05, delay: 1}
)";

const char* kPlain = R"(task: homing
anchors: [[-5, -5], [5, -5], [0, 5]]
controller: {gain: -5, pairs: all}
agents:
  - {start: [3, 4], target: [0, 0]}
  - {start: [-6, 2], target: [1, -1]}
seed: 1
simulation: {integrator: euler, dt: 0.01, duration: 1}
)";

// Formations: a single integrator with uniform noise (RK4: four exchanges per step); a unicycle
// body with Gaussian noise, dropouts and outliers switching shapes mid-run; sampled data with a
// delay and dropouts; the same with 9 agents (more than RangeSubsetEstimator::kMaxCachedAnchors:
// the downdated path, which in run sums the lost ranges' measured values and takes them out
// again, while live never saw them: equal to rounding, not bit for bit).
const char* kFormationNoisy = R"(task: formation
formation: [[0, 0], [4, 0], [4, 3], [0, 3]]
start: {perturbation: 1}
controller: {law: distance-coupled, gain: -3, pairs: all}
noise: {model: uniform, magnitude: 0.02}
seed: 2
simulation: {integrator: rk4, dt: 0.01, duration: 0.6}
)";

// Ideal ranges: run takes the law's affine exact path (estimate_exact), live estimates from ranges.
const char* kFormationIdeal = R"(task: formation
formation: [[0, 0], [4, 0], [4, 3], [0, 3]]
start: {perturbation: 1}
controller: {law: distance-coupled, gain: -3, pairs: all}
seed: 2
simulation: {integrator: euler, dt: 0.01, duration: 0.3}
)";

const char* kFormationFaulty = R"(task: formation
formation_schedule:
  - {t: 0, formation: [[0, 0], [4, 0], [4, 3], [0, 3]]}
  - {t: 0.3, formation: [[0, 0], [5, 0], [2, 3], [1, 1]]}
start: {perturbation: 1, heading: [0, 90, 180, -90]}
controller: {law: distance-coupled, gain: -2, pairs: all}
agent_model: {dynamics: unicycle, offset: 0.2, max_speed: 2.0, max_turn_rate: 4.0}
noise: {model: gaussian, magnitude: 0.03, dropout: 0.15, outliers: {probability: 0.05, magnitude: [0.2, 1]}}
seed: 7
simulation: {integrator: euler, dt: 0.01, duration: 0.6}
)";

const char* kFormationSampled = R"(task: formation
formation: [[0, 0], [3, 0], [6, 1], [0, 3]]
start: {perturbation: 0.5}
controller: {law: distance-coupled, gain: -2, pairs: all}
noise: {model: uniform, magnitude: 0.02, dropout: 0.2}
seed: 3
simulation: {integrator: euler, dt: 0.01, duration: 0.4}
control: {period: 0.05, delay: 1}
)";

const char* kFormationNine = R"(task: formation
formation: [[0, 0], [3, 0], [6, 0], [0, 3], [3, 3], [6, 4], [0, 6], [3, 6], [6, 6]]
start: {perturbation: 0.5}
controller: {law: distance-coupled, gain: -2, pairs: all}
noise: {model: uniform, magnitude: 0.02, dropout: 0.1}
seed: 3
simulation: {integrator: euler, dt: 0.01, duration: 0.4}
control: {period: 0.05, delay: 1}
)";

std::string sq(const std::string& s) { return "'" + s + "'"; }
std::string binary() { return sq(test_program()); }

void expect_same_folder(const fs::path& a, const fs::path& b) {
  for (const char* f : {"trajectory.csv", "metrics.csv", "summary.json"}) {
    SCOPED_TRACE(f);
    const std::string x = read_file(a / f), y = read_file(b / f);
    EXPECT_FALSE(x.empty());
    EXPECT_TRUE(x == y) << "run and plant differ in " << f;
  }
}

// Every number within 1e-12 (relative above 1), everything else equal: csv cell by cell, JSON
// value by value.
void expect_near_json(const nlohmann::json& a, const nlohmann::json& b, const std::string& where) {
  if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    EXPECT_LE(std::abs(x - y), 1e-12 * std::max(1.0, std::abs(x))) << where << ": " << x << " vs " << y;
    return;
  }
  ASSERT_EQ(a.type(), b.type()) << where;
  if (a.is_object() || a.is_array()) {
    ASSERT_EQ(a.size(), b.size()) << where;
    for (auto it = a.begin(); it != a.end(); ++it) {
      const std::string key = a.is_object() ? it.key() : std::to_string(std::distance(a.begin(), it));
      const auto& other =
          a.is_object() ? b.at(it.key()) : b.at(static_cast<std::size_t>(std::distance(a.begin(), it)));
      expect_near_json(*it, other, where + "." + key);
    }
    return;
  }
  EXPECT_EQ(a, b) << where;
}

void expect_near_folder(const fs::path& a, const fs::path& b) {
  for (const char* f : {"trajectory.csv", "metrics.csv"}) {
    SCOPED_TRACE(f);
    const std::string x = read_file(a / f), y = read_file(b / f);
    std::stringstream xs(x), ys(y);
    std::string xl, yl;
    int line = 0, differing = 0;
    while (std::getline(xs, xl)) {
      ++line;
      ASSERT_TRUE(std::getline(ys, yl)) << "line " << line;
      std::stringstream xc(xl), yc(yl);
      for (std::string u, v; std::getline(xc, u, ',');) {
        ASSERT_TRUE(std::getline(yc, v, ',')) << "line " << line;
        if (u == v) continue;
        ++differing;
        const double p = std::stod(u), q = std::stod(v);
        EXPECT_LE(std::abs(p - q), 1e-12 * std::max(1.0, std::abs(p)))
            << "line " << line << ": " << u << " vs " << v;
      }
    }
    EXPECT_FALSE(std::getline(ys, yl)) << "more lines in " << b / f;
    EXPECT_GT(line, 10);
    ::testing::Test::RecordProperty(std::string("differing_cells_") + f, differing);
  }
  expect_near_json(nlohmann::json::parse(read_file(a / "summary.json")),
                   nlohmann::json::parse(read_file(b / "summary.json")), "summary");
}

std::vector<nlohmann::json> json_lines(const std::string& text) {
  std::vector<nlohmann::json> out;
  std::size_t from = 0;
  for (auto nl = text.find('\n'); nl != std::string::npos; from = nl + 1, nl = text.find('\n', from))
    out.push_back(nlohmann::json::parse(text.substr(from, nl - from)));
  return out;
}

// Waits (bounded) until `path` holds at least `lines` lines; returns its text.
std::string wait_for_lines(const fs::path& path, std::size_t lines) {
  std::string text;
  for (int i = 0; i < 500; ++i) {
    text = fs::exists(path) ? read_file(path) : "";
    if (static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')) >= lines) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return text;
}

}  // namespace

TEST(LiveCli, LockstepPlantAndLiveReproduceRunByteForByte) {
  for (const auto& [yaml, live_flags] :
       {std::pair<const char*, const char*>{kFaulty, ""}, {kWaypoints, ""}, {kSampled, " --per-epoch"}}) {
    const TempDir dir("live_lockstep");
    write_file(dir / "s.yaml", yaml);
    const auto run = run_dcoupling(
        {"run", (dir / "s.yaml").string(), "--out", (dir / "run").string(), "--figures", "none"});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    const auto plant =
        run_dcoupling({"plant", (dir / "s.yaml").string(), "--lockstep", "--out", (dir / "plant").string(),
                       "--spawn", binary() + " live " + sq((dir / "s.yaml").string()) + live_flags});
    ASSERT_EQ(plant.exit_code, 0) << plant.err;
    EXPECT_NE(plant.err.find("live: lines"), std::string::npos) << plant.err;  // live's counters
    EXPECT_NE(plant.err.find("plant (lockstep)"), std::string::npos) << plant.err;
    expect_same_folder(dir / "run", dir / "plant");
  }
}

TEST(LiveCli, TwoProcessesOverFifosAndOverUdpLoopbackAreRunToo) {
  const TempDir dir("live_fifo");
  const fs::path s = dir / "s.yaml";
  write_file(s, kFaulty);
  ASSERT_EQ(::mkfifo((dir / "ranges").c_str(), 0600), 0);
  ASSERT_EQ(::mkfifo((dir / "commands").c_str(), 0600), 0);
  const std::string d = sq(dir.path().string());
  // The same relative scenario name for all three (summary.json records it).
  ASSERT_EQ(std::system(
                ("cd " + d + " && " + binary() + " run s.yaml --out run --figures none >/dev/null").c_str()),
            0);
  std::string line = "cd " + d + " && (" + binary() +
                     " live s.yaml < ranges > commands 2> live.err; echo $? > live.rc) & cd " + d + " && " +
                     binary() +
                     " plant s.yaml --lockstep --commands commands --out fifo > ranges 2> plant.err; echo $? "
                     "> plant.rc; wait";
  ASSERT_EQ(std::system(line.c_str()), 0);
  EXPECT_EQ(read_file(dir / "plant.rc"), "0\n") << read_file(dir / "plant.err");
  EXPECT_EQ(read_file(dir / "live.rc"), "0\n") << read_file(dir / "live.err");
  expect_same_folder(dir / "run", dir / "fifo");

  // UDP on 127.0.0.1 only: live binds P, the plant binds P + 1 for the commands.
  const int port = 20000 + static_cast<int>(::getpid() % 20000) * 2 % 40000;
  const std::string p = std::to_string(port), q = std::to_string(port + 1);
  line = "cd " + d + " && (" + binary() + " live s.yaml --input udp://127.0.0.1:" + p +
         " --output udp://127.0.0.1:" + q + " 2> live_udp.err & echo $! > live.pid; " +
         "until grep -q listening live_udp.err; do sleep 0.05; done; " + binary() +
         " plant s.yaml --lockstep --commands udp://127.0.0.1:" + q + " --output udp://127.0.0.1:" + p +
         " --out udp 2> plant_udp.err; echo $? > plant_udp.rc; kill -INT $(cat live.pid); wait)";
  ASSERT_EQ(std::system(line.c_str()), 0);
  EXPECT_EQ(read_file(dir / "plant_udp.rc"), "0\n") << read_file(dir / "plant_udp.err");
  expect_same_folder(dir / "run", dir / "udp");
}

TEST(LiveCli, OneJsonCommandPerEpochWithFaultsCountedAndReported) {
  const TempDir dir("live_faults");
  write_file(dir / "s.yaml", kPlain);
  // Agent 0 at (1, 2): epoch 0 complete, a malformed line, epoch 1 late (after 2), agent 1 held.
  std::string in = "t,epoch,anchor_id,tag_id,range\n";
  const double a[3][2] = {{-5, -5}, {5, -5}, {0, 5}};
  auto r = [&](int i) { return std::to_string(std::hypot(1 - a[i][0], 2 - a[i][1])); };
  for (int i = 0; i < 3; ++i) in += "0," + std::string("0,") + std::to_string(i) + ",0," + r(i) + "\n";
  in += "0.01,2,0,0,not-a-number\n";
  for (int i = 0; i < 3; ++i) in += "0.02,2," + std::to_string(i) + ",0," + r(i) + "\n";
  in += "0.01,1,0,0," + r(0) + "\n";
  in += "0.03,3,0,1,4.0\n0.03,3,,1,\n";
  in += "0.03,3,0,99,4.0\n";
  const auto result = run_dcoupling({"live", (dir / "s.yaml").string()}, in);
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto lines = json_lines(result.out);
  ASSERT_EQ(lines.size(), 3u) << result.out;
  EXPECT_EQ(lines[0]["status"], "ok");
  EXPECT_NEAR(lines[0]["estimate"][0].get<double>(), 1.0, 1e-5);
  EXPECT_NEAR(lines[0]["command"][1].get<double>(), -10.0, 1e-4);
  EXPECT_EQ(lines[1]["t"], 0.02);
  EXPECT_EQ(lines[2]["agent"], 1);
  EXPECT_EQ(lines[2]["status"], "held");
  EXPECT_EQ(lines[2]["command"], nlohmann::json::array({0.0, 0.0}));
  EXPECT_NE(result.err.find("<stdin>:5:5: range: expected a finite number, got 'not-a-number'; line skipped"),
            std::string::npos)
      << result.err;
  EXPECT_NE(result.err.find("malformed 1, late epochs dropped 1 (1 lines)"), std::string::npos) << result.err;
  EXPECT_NE(result.err.find("other tags 1, held 1"), std::string::npos) << result.err;

  const auto strict = run_dcoupling({"live", (dir / "s.yaml").string(), "--strict"}, in);
  EXPECT_EQ(strict.exit_code, 2);
  EXPECT_NE(strict.err.find("error: <stdin>:5:5: range: expected a finite number, got 'not-a-number'"),
            std::string::npos)
      << strict.err;
  const auto stopped = json_lines(strict.out);  // the robot is stopped before the error exit
  ASSERT_EQ(stopped.size(), 3u);
  EXPECT_EQ(stopped[1]["status"], "stopped");
  EXPECT_EQ(stopped[2]["status"], "stopped");
}

TEST(LiveCli, SignalsStopEveryAgentWithAZeroCommandAndTheWatchdogSaysStale) {
  for (const int signal : {SIGTERM, SIGINT}) {
    const TempDir dir("live_signal");
    write_file(dir / "s.yaml", kPlain);
    ASSERT_EQ(::mkfifo((dir / "in").c_str(), 0600), 0);
    const int pid = spawn_dcoupling(
        {"live", (dir / "s.yaml").string(), "--input", (dir / "in").string(), "--watchdog", "50"},
        dir.path());
    const int fifo = ::open((dir / "in").c_str(), O_WRONLY);  // blocks until live opens it
    ASSERT_GE(fifo, 0);
    const std::string epoch = "0,0,0,1,5\n0,0,1,1,6\n0,0,2,1,7\n";
    ASSERT_EQ(::write(fifo, epoch.data(), epoch.size()), static_cast<ssize_t>(epoch.size()));
    // The command, then (no more ranges) the watchdog's stale zero command.
    const std::string before = wait_for_lines(dir / "spawn.stdout", 2);
    ::kill(pid, signal);
    EXPECT_EQ(wait_dcoupling(pid), 128 + signal);
    ::close(fifo);
    const auto lines = json_lines(read_file(dir / "spawn.stdout"));
    ASSERT_EQ(lines.size(), 4u) << before;
    EXPECT_EQ(lines[0]["status"], "ok");
    EXPECT_EQ(lines[1]["status"], "stale");
    EXPECT_EQ(lines[1]["agent"], 1);
    EXPECT_EQ(lines[1]["command"], nlohmann::json::array({0.0, 0.0}));
    EXPECT_EQ(lines[2]["status"], "stopped");
    EXPECT_EQ(lines[2]["agent"], 0);
    EXPECT_EQ(lines[3]["status"], "stopped");
    EXPECT_EQ(lines[3]["command"], nlohmann::json::array({0.0, 0.0}));
    EXPECT_NE(read_file(dir / "spawn.stderr").find("stale 1, stopped 2"), std::string::npos);
  }
}

TEST(LiveCli, RealTimePlantConvergesAndCountsWhatWasLate) {
  const TempDir dir("live_realtime");
  write_file(dir / "s.yaml", R"(task: homing
anchors: [[-5, -5], [5, -5], [0, 5]]
controller: {gain: -8, pairs: all}
agents:
  - {start: [2, 1], target: [0, 0]}
noise: {model: uniform, magnitude: 0.01, dropout: 0.1}
seed: 2
simulation: {integrator: euler, dt: 0.01, duration: 0.8}
)");
  const auto plant = run_dcoupling({"plant", (dir / "s.yaml").string(), "--out", (dir / "rt").string(),
                                    "--spawn", binary() + " live " + sq((dir / "s.yaml").string())});
  ASSERT_EQ(plant.exit_code, 0) << plant.err;
  EXPECT_NE(plant.err.find("plant (real time)"), std::string::npos) << plant.err;
  EXPECT_NE(plant.err.find("evaluations without a fresh command"), std::string::npos) << plant.err;
  EXPECT_NE(plant.err.find("ranges lost"), std::string::npos) << plant.err;
  const auto summary = nlohmann::json::parse(read_file(dir / "rt" / "summary.json"));
  // From |x - x*| = 2.2 the loop with gain 8 for 0.8 s ends within the noise of the target.
  const auto& final = summary["agents"][0]["final"];
  EXPECT_LT(std::hypot(final[0].get<double>(), final[1].get<double>()), 0.05) << summary.dump();
}

TEST(LiveCli, AFormationReadsInterAgentRangesWithTheOtherAgentsTagAsAnchor) {
  const TempDir dir("live_formation");
  write_file(dir / "f.yaml", R"(task: formation
formation: [[0, 0], [4, 0], [0, 3]]
start: {positions: [[0, 0], [4, 0], [0, 3]]}
controller: {law: distance-coupled, gain: -5, pairs: all}
simulation: {integrator: euler, dt: 0.01, duration: 1}
)");
  // Tags a, b, c; each agent's epoch has its ranges to the two others (here at X_eq: commands 0).
  const std::string in =
      "t,epoch,anchor_id,tag_id,range\n0,0,b,a,4\n0,0,c,a,3\n0,0,a,b,4\n0,0,c,b,5\n0,0,a,c,3\n0,0,b,c,5\n";
  const auto result = run_dcoupling({"live", (dir / "f.yaml").string(), "--tags", "a,b,c"}, in);
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto lines = json_lines(result.out);
  ASSERT_EQ(lines.size(), 3u) << result.out;
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(lines[static_cast<std::size_t>(k)]["agent"], k);
    EXPECT_EQ(lines[static_cast<std::size_t>(k)]["status"], "ok");
    const auto& u = lines[static_cast<std::size_t>(k)]["command"];
    EXPECT_NEAR(std::hypot(u[0].get<double>(), u[1].get<double>()), 0.0, 1e-9);
  }
  EXPECT_NEAR(lines[1]["estimate"][0].get<double>(), 4.0, 1e-12);
}

TEST(LiveCli, LockstepFormationPlantAndLiveReproduceRun) {
  struct Case {
    const char* yaml;
    const char* live_flags;
    bool bit_for_bit;
  };
  for (const auto& [yaml, live_flags, bit_for_bit] :
       {Case{kFormationNoisy, "", true}, Case{kFormationFaulty, " --tags a,b,c,d", true},
        Case{kFormationSampled, " --per-epoch", true}, Case{kFormationNine, " --per-epoch", false},
        Case{kFormationIdeal, "", false}}) {
    SCOPED_TRACE(live_flags);
    const TempDir dir("live_formation_lockstep");
    write_file(dir / "s.yaml", yaml);
    const auto run = run_dcoupling(
        {"run", (dir / "s.yaml").string(), "--out", (dir / "run").string(), "--figures", "none"});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    std::vector<std::string> plant_args{"plant",
                                        (dir / "s.yaml").string(),
                                        "--lockstep",
                                        "--out",
                                        (dir / "plant").string(),
                                        "--spawn",
                                        binary() + " live " + sq((dir / "s.yaml").string()) + live_flags};
    if (std::string(live_flags).find("--tags") != std::string::npos) {
      plant_args.push_back("--tags");
      plant_args.push_back("a,b,c,d");
    }
    const auto plant = run_dcoupling(plant_args);
    ASSERT_EQ(plant.exit_code, 0) << plant.err;
    EXPECT_NE(plant.err.find("plant (lockstep): formation"), std::string::npos) << plant.err;
    EXPECT_NE(plant.err.find("live: lines"), std::string::npos) << plant.err;
    if (bit_for_bit)
      expect_same_folder(dir / "run", dir / "plant");
    else
      expect_near_folder(dir / "run", dir / "plant");
  }
}

TEST(LiveCli, RealTimeFormationPlantConvergesAndCountsWhatWasLost) {
  const TempDir dir("live_formation_realtime");
  write_file(dir / "s.yaml", R"(task: formation
formation: [[0, 0], [4, 0], [0, 3]]
start: {positions: [[0.3, -0.2], [4.2, 0.3], [-0.2, 3.3]]}
controller: {law: distance-coupled, gain: -8, pairs: all}
noise: {model: uniform, magnitude: 0.01, dropout: 0.1}
seed: 2
simulation: {integrator: euler, dt: 0.01, duration: 0.8}
)");
  const auto plant = run_dcoupling({"plant", (dir / "s.yaml").string(), "--out", (dir / "rt").string(),
                                    "--spawn", binary() + " live " + sq((dir / "s.yaml").string())});
  ASSERT_EQ(plant.exit_code, 0) << plant.err;
  EXPECT_NE(plant.err.find("plant (real time): formation"), std::string::npos) << plant.err;
  EXPECT_NE(plant.err.find("evaluations without a fresh command"), std::string::npos) << plant.err;
  // 3 agents x 2 ranges x 80 steps (+ the final row) sent or lost, 10 % of them lost.
  const auto at = plant.err.find("ranges sent ");
  ASSERT_NE(at, std::string::npos) << plant.err;
  const long sent = std::stol(plant.err.substr(at + 12));
  const long lost = std::stol(plant.err.substr(plant.err.find("ranges lost ") + 12));
  EXPECT_EQ(sent + lost, 3 * 2 * 81) << plant.err;
  EXPECT_GT(lost, 10) << plant.err;
  EXPECT_LT(lost, 100) << plant.err;
  const auto summary = nlohmann::json::parse(read_file(dir / "rt" / "summary.json"));
  // W starts near 0.3 (the perturbation); gain 8 for 0.8 s leaves it at the noise's level.
  const double initial = summary["initial_W"].get<double>(), final = summary["final_W"].get<double>();
  EXPECT_GT(initial, 0.05) << summary.dump();
  EXPECT_LT(final, 0.05 * initial) << summary.dump();
}

TEST(LiveCli, FormationPlantRefusesTheGradientLawAndASafetyBlock) {
  const TempDir dir("live_formation_refused");
  write_file(dir / "g.yaml", R"(task: formation
formation: [[0, 0], [4, 0], [0, 3]]
start: {perturbation: 0.5}
controller: {law: gradient, gain: 1}
simulation: {dt: 0.01, duration: 0.1}
)");
  const auto plant = run_dcoupling({"plant", (dir / "g.yaml").string(), "--lockstep", "--spawn", "cat"});
  EXPECT_EQ(plant.exit_code, 2);
  EXPECT_NE(plant.err.find("controller.law: expected distance-coupled"), std::string::npos) << plant.err;
  EXPECT_NE(plant.err.find("got gradient"), std::string::npos) << plant.err;
  write_file(dir / "s.yaml", std::string(kFormationNoisy) + "safety: {radius: 0.2, gamma: 5}\n");
  const auto safe = run_dcoupling(
      {"plant", (dir / "s.yaml").string(), "--lockstep", "--spawn", "cat", "--out", (dir / "out").string()});
  EXPECT_EQ(safe.exit_code, 2);
  EXPECT_NE(safe.err.find("safety: expected no safety: block"), std::string::npos) << safe.err;
  EXPECT_FALSE(fs::exists(dir / "out")) << "no half-written output";
}

TEST(LiveCli, AFormationRefusesTheGradientLawAndTrackSayingWhy) {
  const TempDir dir("live_formation_refusals");
  write_file(dir / "g.yaml", R"(task: formation
formation: [[0, 0], [4, 0], [0, 3]]
start: {perturbation: 0.5}
controller:
  law: gradient
  gain: 1
simulation: {dt: 0.01, duration: 0.1}
)");
  const auto gradient = run_dcoupling({"live", (dir / "g.yaml").string()}, "");
  EXPECT_EQ(gradient.exit_code, 2);
  // Located at the law's line and column: the directions are what ranges do not carry.
  EXPECT_NE(gradient.err.find("g.yaml:5:8: controller.law: expected distance-coupled"), std::string::npos)
      << gradient.err;
  EXPECT_NE(gradient.err.find("needs the directions x_j - x_k"), std::string::npos) << gradient.err;
  EXPECT_TRUE(gradient.out.empty()) << gradient.out;
  const auto plant = run_dcoupling({"plant", (dir / "g.yaml").string(), "--lockstep", "--spawn", "cat"});
  EXPECT_NE(plant.err.find("g.yaml:5:8: controller.law"), std::string::npos) << plant.err;

  write_file(dir / "d.yaml", std::string(kFormationNoisy));
  const auto track = run_dcoupling({"live", (dir / "d.yaml").string(), "--track"}, "");
  EXPECT_EQ(track.exit_code, 2);
  EXPECT_NE(
      track.err.find("--track: expected a homing scenario (the tracker fits a moving tag to fixed anchors"),
      std::string::npos)
      << track.err;
  EXPECT_NE(track.err.find("got a formation scenario"), std::string::npos) << track.err;
}
