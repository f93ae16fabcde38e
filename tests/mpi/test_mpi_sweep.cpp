// Distributed and checkpointed sweeps through the real binary: the same bytes from 1 process
// and from `mpirun -np 2/3` (any --threads), bad input reported once with exit 2 and no
// output, a failing or killed rank ending the job with no output, and a run killed with a
// signal resuming from its checkpoint to the bytes of an uninterrupted run.
#include <fcntl.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <thread>

#include "cli_harness.hpp"

extern char** environ;

using namespace dcoupling::testing;
namespace fs = std::filesystem;

namespace {

const char* kScenario =
    "task: homing\n"
    "anchors: [[-5, -5], [5, -5], [0, 5], [4, 4]]\n"
    "controller: {gain: -5}\n"
    "agents:\n  - {start: [1, 1]}\n"
    "noise: {model: uniform, magnitude: 0.3}\n"
    "seed: 5\n"
    "simulation: {dt: 0.01, duration: 20, converged_below: 0.05, diverged_above: 1.0e4}\n";

// Converging trials run the whole 20000 steps (about a millisecond each), diverging ones stop
// early: a run long enough to kill mid-way, and points 100x apart in cost.
std::string slow_scenario() {
  std::string s = kScenario;
  s.replace(s.find("duration: 20, converged_below: 0.05"), 35, "duration: 200, converged_below: 1.0e-12");
  return s;
}

std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// `mpirun -np N dcoupling ARGS...` with stdout/stderr captured. With a fault ("throw@R" or
// "kill@R"), the program's fault-injection build (tests/mpi/fault_injection) runs instead,
// and rank R fails after its first finished range.
CommandResult run_mpi(int ranks, const std::vector<std::string>& args, const std::string& fault = "") {
  const TempDir io("mpicmd");
  std::string command =
      quote(test_mpiexec()) + " --allow-run-as-root --oversubscribe -np " + std::to_string(ranks);
  if (!fault.empty()) command = "DCOUPLING_TEST_FAULT=" + fault + " " + command + " -x DCOUPLING_TEST_FAULT";
  command += " " + quote(fault.empty() ? test_program() : test_fault_program());
  for (const auto& a : args) command += " " + quote(a);
  command += " </dev/null >" + quote((io / "out").string()) + " 2>" + quote((io / "err").string());
  const int status = std::system(command.c_str());
  CommandResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = read_file(io / "out");
  r.err = read_file(io / "err");
  return r;
}

std::vector<std::string> sweep_args(const fs::path& scenario, const fs::path& out,
                                    const std::string& rotations, int trials, int threads) {
  return {
      "sweep",     scenario.string(),       "--rotations", rotations,   "--trials", std::to_string(trials),
      "--threads", std::to_string(threads), "--out",       out.string()};
}

// Every file of a folder by name -> bytes.
std::vector<std::pair<std::string, std::string>> folder(const fs::path& dir) {
  std::vector<std::pair<std::string, std::string>> files;
  for (const auto& name : list_files(dir)) files.emplace_back(name, read_file(dir / name));
  return files;
}

// Same file names with the same bytes; names the first difference (not the whole PNG).
::testing::AssertionResult same_folder(const fs::path& a, const fs::path& b) {
  const auto x = folder(a), y = folder(b);
  if (x.empty()) return ::testing::AssertionFailure() << a << " is empty";
  for (std::size_t i = 0; i < std::max(x.size(), y.size()); ++i) {
    if (i >= x.size() || i >= y.size() || x[i].first != y[i].first)
      return ::testing::AssertionFailure() << "file lists differ: " << ::testing::PrintToString(list_files(a))
                                           << " vs " << ::testing::PrintToString(list_files(b));
    if (x[i].second != y[i].second) return ::testing::AssertionFailure() << x[i].first << " differs";
  }
  return ::testing::AssertionSuccess();
}

int count(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

int lines(const fs::path& file) {
  const std::string t = read_file(file);
  return static_cast<int>(std::count(t.begin(), t.end(), '\n'));
}

#define REQUIRE_MPI() \
  if (!DCOUPLING_TEST_MPI) GTEST_SKIP() << "MPI not built (DCOUPLING_MPI=OFF or OpenMPI not found)"

}  // namespace

TEST(MpiSweep, RankStatsTellEachRanksShareOfTheTrials) {
  REQUIRE_MPI();
  TempDir dir("mpi");
  write_file(dir / "s.yaml", kScenario);
  auto args = sweep_args(dir / "s.yaml", dir / "out", "-360:360:30", 6, 1);
  args.push_back("--rank-stats");
  const auto r = run_mpi(2, args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // One line per rank, from rank 0: "rank R trials,cpu_seconds: T C"; the trials add up to the
  // grid's 25 points x 6 trials.
  int total = 0, ranks_seen = 0;
  std::istringstream lines(r.err);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("rank ", 0) != 0) continue;
    int rank = -1, trials = -1;
    double cpu = -1;
    ASSERT_EQ(std::sscanf(line.c_str(), "rank %d trials,cpu_seconds: %d %lf", &rank, &trials, &cpu), 3) << line;
    EXPECT_EQ(rank, ranks_seen++);
    EXPECT_GE(trials, 0);
    EXPECT_GE(cpu, 0.0);
    total += trials;
  }
  EXPECT_EQ(ranks_seen, 2) << r.err;
  EXPECT_EQ(total, 25 * 6) << r.err;
  // Without the flag: no such lines.
  const auto quiet = run_mpi(2, sweep_args(dir / "s.yaml", dir / "out2", "-360:360:30", 6, 1));
  ASSERT_EQ(quiet.exit_code, 0) << quiet.err;
  EXPECT_EQ(quiet.err.find("trials,cpu_seconds"), std::string::npos) << quiet.err;
}

TEST(MpiSweep, RanksAndThreadsGiveTheBytesOfOneProcess) {
  REQUIRE_MPI();
  TempDir dir("mpi");
  write_file(dir / "s.yaml", kScenario);
  // Rotation sweep (CSV + figure), a 2-D grid (CSV only) and a grid over a scenario key
  // (sweep --vary: every rank reads the scenario again per value).
  const std::vector<std::vector<std::string>> extras = {
      {}, {"--perturbations", "0:2:1"}, {"--vary", "noise.magnitude=0:0.4:0.2"}};
  for (std::size_t e = 0; e < extras.size(); ++e) {
    auto args = [&](const fs::path& out, int threads) {
      auto a = sweep_args(dir / "s.yaml", out, "-360:360:30", 6, threads);
      a.insert(a.end(), extras[e].begin(), extras[e].end());
      return a;
    };
    const fs::path reference = dir / ("one-" + std::to_string(e));
    const auto one = run_dcoupling(args(reference, 1));
    ASSERT_EQ(one.exit_code, 0) << one.err;
    ASSERT_EQ(list_files(reference).size(), e == 0 ? 4u : 1u);  // roa.csv (+ roa.gp, roa.svg, roa.png)
    for (const auto& [ranks, threads] : {std::pair{2, 1}, std::pair{3, 1}, std::pair{2, 2}}) {
      const fs::path out =
          dir / ("np" + std::to_string(ranks) + "t" + std::to_string(threads) + "-" + std::to_string(e));
      const auto r = run_mpi(ranks, args(out, threads));
      ASSERT_EQ(r.exit_code, 0) << r.err;
      const auto summary = [](const std::string& text) { return text.substr(0, text.find("; wrote ")); };
      EXPECT_EQ(summary(r.out), summary(one.out)) << r.out;
      EXPECT_EQ(count(r.out, "\n"), 1) << "one summary line, from rank 0 only:\n" << r.out;
      EXPECT_TRUE(same_folder(out, reference)) << ranks << " ranks, " << threads << " threads";
    }
  }
}

// reproduce spreads its region-of-attraction sweeps over the ranks: every experiment's folder
// holds the bytes of a one-process run (report.* differ only in the elapsed seconds).
TEST(MpiReproduce, RanksGiveTheBytesOfOneProcessAndRankZeroAloneReports) {
  REQUIRE_MPI();
  TempDir dir("mpi-reproduce");
  auto args = [&](const fs::path& out, int threads) {
    return std::vector<std::string>{"reproduce", "--quick",   "--figures",
                                    "none",      "--threads", std::to_string(threads),
                                    "--out",     out.string()};
  };
  const auto one = run_dcoupling(args(dir / "one", 1));
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const auto without_seconds = [](std::string text) {
    for (const std::string key : {"\"elapsed_seconds\": ", "(seed 1, "}) {
      const auto at = text.find(key);
      if (at != std::string::npos)
        text.erase(at + key.size(), text.find_first_of(",\n s", at + key.size()) - at - key.size());
    }
    return text;
  };
  for (const auto& [ranks, threads] : {std::pair{2, 1}, std::pair{3, 1}, std::pair{2, 2}}) {
    const fs::path out = dir / ("np" + std::to_string(ranks) + "t" + std::to_string(threads));
    const auto r = run_mpi(ranks, args(out, threads));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(count(r.out, "experiments agree with the paper"), 1) << "rank 0 alone reports:\n" << r.out;
    EXPECT_EQ(list_files(out), list_files(dir / "one"));
    for (const auto& name : list_files(dir / "one")) {
      if (fs::is_directory(dir / "one" / name)) {
        EXPECT_TRUE(same_folder(out / name, dir / "one" / name))
            << name << ", " << ranks << " ranks, " << threads << " threads";
      } else {
        EXPECT_EQ(without_seconds(read_file(out / name)), without_seconds(read_file(dir / "one" / name)))
            << name;
      }
    }
  }
  const auto bad = run_mpi(2, {"reproduce", "--quick", "--seed", "-1", "--out", (dir / "bad").string()});
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
  EXPECT_EQ(count(bad.err, "--seed: expected an integer"), 1) << bad.err;
  EXPECT_FALSE(fs::exists(dir / "bad"));
  // A rank failing in the first sweep ends the whole job (no rank left waiting for the second).
  const auto failed = run_mpi(3, args(dir / "failed", 1), "throw@2");
  EXPECT_EQ(failed.exit_code, 1) << failed.err;
  EXPECT_EQ(count(failed.err, "error: "), 1) << failed.err;
  EXPECT_NE(failed.err.find("error: rank 2 failed: injected fault"), std::string::npos) << failed.err;
  EXPECT_FALSE(fs::exists(dir / "failed" / "report.md"));
}

TEST(MpiOtherVerbs, RankZeroRunsThemAloneOnce) {
  REQUIRE_MPI();
  TempDir dir("mpi-run");
  write_file(dir / "s.yaml", kScenario);
  const auto one =
      run_dcoupling({"run", (dir / "s.yaml").string(), "--figures", "none", "--out", (dir / "one").string()});
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const auto r =
      run_mpi(2, {"run", (dir / "s.yaml").string(), "--figures", "none", "--out", (dir / "np2").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(count(r.err, "warning: only sweep and reproduce use MPI ranks; rank 0 runs run alone"), 1)
      << r.err;
  EXPECT_EQ(count(r.out, "\n"), count(one.out, "\n")) << "one report, from rank 0:\n" << r.out;
  EXPECT_TRUE(same_folder(dir / "np2", dir / "one"));
}

TEST(MpiSweep, BadInputIsReportedOnceWithExitTwoAndNoOutput) {
  REQUIRE_MPI();
  TempDir dir("mpi");
  write_file(dir / "s.yaml", kScenario);
  write_file(dir / "bad.yaml", "task: homing\nanchors: [[-5, -5], [5, -5]]\ncontroller: {gain: nope}\n");
  const fs::path out = dir / "out";
  // Each case's message, which must appear exactly once.
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {sweep_args(dir / "s.yaml", out, "0:10", 2, 1), "FROM:TO:STEP"},
      {sweep_args(dir / "bad.yaml", out, "0:90:45", 2, 1), "bad.yaml:3:"},
      {sweep_args(dir / "missing.yaml", out, "0:90:45", 2, 1), "cannot open"},
      {{"sweep", (dir / "s.yaml").string(), "--rotations", "0:90:45", "--trials", "0"}, "--trials"},
  };
  for (const auto& [args, message] : cases) {
    for (int ranks : {2, 3}) {
      const auto r = run_mpi(ranks, args);
      EXPECT_EQ(r.exit_code, 2) << r.err;
      EXPECT_EQ(count(r.err, message), 1) << "exactly one message:\n" << r.err;
      EXPECT_FALSE(fs::exists(out));
    }
  }
}

TEST(MpiSweep, AFailingRankEndsTheJobWithOneMessageAndItsCheckpointResumes) {
  REQUIRE_MPI();
  TempDir dir("mpi");
  write_file(dir / "s.yaml", kScenario);
  const auto one = run_dcoupling(sweep_args(dir / "s.yaml", dir / "one", "-180:180:20", 8, 1));
  ASSERT_EQ(one.exit_code, 0) << one.err;
  auto args = sweep_args(dir / "s.yaml", dir / "out", "-180:180:20", 8, 1);
  args.insert(args.end(), {"--checkpoint", (dir / "c.ckpt").string()});

  const auto failed = run_mpi(3, args, "throw@1");
  EXPECT_EQ(failed.exit_code, 1) << failed.err;
  EXPECT_EQ(count(failed.err, "error: "), 1) << failed.err;
  EXPECT_NE(failed.err.find("error: rank 1 failed: injected fault"), std::string::npos) << failed.err;
  EXPECT_TRUE(list_files(dir / "out").empty()) << "no output, not even a partial file";

  const auto resumed = run_mpi(3, args);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_TRUE(same_folder(dir / "out", dir / "one"));
}

TEST(MpiSweep, AKilledRankEndsTheJobWithoutOutputAndTheCheckpointResumesToTheSameBytes) {
  REQUIRE_MPI();
  TempDir dir("mpi");
  write_file(dir / "s.yaml", kScenario);
  const auto one = run_dcoupling(sweep_args(dir / "s.yaml", dir / "one", "-180:180:20", 8, 1));
  ASSERT_EQ(one.exit_code, 0) << one.err;
  auto args = sweep_args(dir / "s.yaml", dir / "out", "-180:180:20", 8, 1);
  args.insert(args.end(), {"--checkpoint", (dir / "c.ckpt").string()});

  const auto killed = run_mpi(2, args, "kill@1");
  EXPECT_NE(killed.exit_code, 0);
  EXPECT_NE(killed.err.find("signal 9"), std::string::npos) << killed.err;
  EXPECT_TRUE(list_files(dir / "out").empty());

  // Resumed on another number of ranks: the checkpoint does not depend on them.
  const auto resumed = run_mpi(3, args);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_TRUE(same_folder(dir / "out", dir / "one"));
  EXPECT_NE(resumed.out.find("checkpoint: "), std::string::npos) << resumed.out;
}

TEST(SweepCheckpointCli, ARunKilledWithASignalResumesToTheBytesOfAnUninterruptedRun) {
  TempDir dir("ckpt");
  write_file(dir / "s.yaml", slow_scenario());
  const std::string rotations = "-180:180:5";  // 73 points
  const int trials = 24;
  const auto one = run_dcoupling(sweep_args(dir / "s.yaml", dir / "one", rotations, trials, 1));
  ASSERT_EQ(one.exit_code, 0) << one.err;

  auto args = sweep_args(dir / "s.yaml", dir / "out", rotations, trials, 1);
  args.insert(args.end(), {"--checkpoint", (dir / "c.ckpt").string()});
  std::vector<std::string> argv_text = {test_program()};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, test_program(), &actions, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&actions);
  // Header (4 lines) + a few finished points, then SIGKILL: nothing is flushed on the way out.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (lines(dir / "c.ckpt") < 4 + 3 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the run finished before it could be killed; make it longer";
  const int done = lines(dir / "c.ckpt") - 4;
  ASSERT_GE(done, 3);
  ASSERT_LT(done, 73);
  EXPECT_TRUE(list_files(dir / "out").empty());

  const auto resumed = run_dcoupling(args);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_NE(
      resumed.out.find("checkpoint: " + std::to_string(done) + " of 73 points were done before this run"),
      std::string::npos)
      << resumed.out;
  EXPECT_TRUE(same_folder(dir / "out", dir / "one"));
  EXPECT_EQ(lines(dir / "c.ckpt"), 4 + 73);

  // Rerun with everything in the checkpoint: no trial runs, and the counts come from the file
  // (an edited line shows up in roa.csv).
  std::string text = read_file(dir / "c.ckpt");
  const std::size_t last = text.rfind("cell ");
  const std::size_t index_end = text.find(' ', last + 5);
  text = text.substr(0, index_end) + " 0 0 " + std::to_string(trials) + "\n";
  write_file(dir / "c.ckpt", text);
  const auto edited = run_dcoupling(args);
  ASSERT_EQ(edited.exit_code, 0) << edited.err;
  EXPECT_NE(edited.out.find("checkpoint: 73 of 73"), std::string::npos) << edited.out;
  EXPECT_NE(read_file(dir / "out/roa.csv")
                .find("," + std::to_string(trials) + ",0,0," + std::to_string(trials) + ",0,"),
            std::string::npos)
      << read_file(dir / "out/roa.csv");
}

TEST(SweepCheckpointCli, ACheckpointOfAnotherSweepIsRefusedWithExitTwo) {
  TempDir dir("ckpt");
  write_file(dir / "s.yaml", kScenario);
  auto args = sweep_args(dir / "s.yaml", dir / "out", "0:180:90", 2, 1);
  args.insert(args.end(), {"--checkpoint", (dir / "c.ckpt").string()});
  ASSERT_EQ(run_dcoupling(args).exit_code, 0);
  const std::string checkpoint = read_file(dir / "c.ckpt");
  const std::string csv = read_file(dir / "out/roa.csv");

  auto other_trials = args;
  other_trials[5] = "3";
  auto other_grid = args;
  other_grid[3] = "0:180:45";
  std::string scenario6 = kScenario;
  scenario6.replace(scenario6.find("seed: 5"), 7, "seed: 6");
  write_file(dir / "s.yaml.6", scenario6);
  auto other_seed = args;
  other_seed[1] = (dir / "s.yaml.6").string();
  for (const auto& a : {other_trials, other_grid, other_seed}) {
    const auto r = run_dcoupling(a);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("c.ckpt:3:13: fingerprint: expected "), std::string::npos) << r.err;
    EXPECT_EQ(read_file(dir / "c.ckpt"), checkpoint);
    EXPECT_EQ(read_file(dir / "out/roa.csv"), csv);
  }
}
