// `dcoupling sweep --vary KEY=FROM:TO:STEP` through the real binary: every cell is the sweep
// of the scenario with that value written in by hand, two axes make a grid whose prediction
// follows each cell's scenario, the bytes do not depend on --threads, bad keys and values are
// located (exit 2, nothing written), and a checkpoint knows which keys it swept.
#include <gtest/gtest.h>

#include <sstream>

#include "cli_harness.hpp"

using namespace dcoupling::testing;

namespace {

// Noisy homing with a convergence threshold the noise makes hard to reach: the counts depend
// on each trial's draws and on the noise magnitude.
const char* kScenario =
    "task: homing\n"
    "anchors: [[-5, -5], [5, -5], [0, 5], [4, 4]]\n"
    "controller: {gain: -5}\n"
    "agents:\n  - {start: [1, 1]}\n"
    "noise: {model: uniform, magnitude: 0.3}\n"
    "seed: 5\n"
    "simulation: {dt: 0.01, duration: 3, converged_below: 1.0e-6, diverged_above: 1.0e4}\n";

// The scenario with `from` replaced by `to` (once; the test fails if it is not there).
std::string edited(const std::string& from, const std::string& to) {
  std::string s = kScenario;
  const std::size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::string header(const std::string& csv) { return csv.substr(0, csv.find('\n')); }

// "a,b,c" -> ("a", "b,c")
std::pair<std::string, std::string> split_first(const std::string& row) {
  const std::size_t comma = row.find(',');
  return {row.substr(0, comma), row.substr(comma + 1)};
}

const std::string kCounts =
    "trials,converged,diverged,undecided,diverged_fraction,predicted_stable,prediction";

}  // namespace

TEST(SweepVaryCli, EveryCellIsTheSweepOfTheScenarioWithTheValueWrittenIn) {
  TempDir dir("vary");
  write_file(dir / "s.yaml", kScenario);
  const auto vary = run_dcoupling({"sweep", (dir / "s.yaml").string(), "--vary", "noise.magnitude=0:0.6:0.2",
                                   "--perturbations", "0:4:2", "--trials", "8", "--figures", "none", "--out",
                                   (dir / "vary").string()});
  ASSERT_EQ(vary.exit_code, 0) << vary.err;
  const std::string csv = read_file(dir / "vary/roa.csv");
  EXPECT_EQ(header(csv), "noise.magnitude,perturbation," + kCounts);
  const auto rows = lines_of(csv);
  ASSERT_EQ(rows.size(), 1u + 4 * 3) << csv;

  // The oracle: the same sweep of files edited by hand (0.2 * 3 is written 0.6, not 0.6000000000000001).
  const std::vector<std::string> values = {"0", "0.2", "0.4", "0.6"};
  for (std::size_t i = 0; i < values.size(); ++i) {
    const std::string file = "e" + std::to_string(i) + ".yaml";
    write_file(dir / file, edited("magnitude: 0.3", "magnitude: " + values[i]));
    const auto one =
        run_dcoupling({"sweep", (dir / file).string(), "--perturbations", "0:4:2", "--trials", "8",
                       "--figures", "none", "--out", (dir / ("o" + std::to_string(i))).string()});
    ASSERT_EQ(one.exit_code, 0) << one.err;
    const auto expected = lines_of(read_file(dir / ("o" + std::to_string(i)) / "roa.csv"));
    ASSERT_EQ(expected.size(), 4u);
    for (std::size_t j = 0; j < 3; ++j) {
      const auto [value, rest] = split_first(rows[1 + 3 * i + j]);
      EXPECT_EQ(value, values[i]) << rows[1 + 3 * i + j];
      EXPECT_EQ(rest, expected[1 + j]) << "magnitude " << values[i] << ", perturbation row " << j;
    }
  }
  // Exact ranges converge in every trial; at 0.6 the noise keeps most trials above 1e-6.
  EXPECT_EQ(split_first(rows[1]).second, "0,8,8,0,0,0,1,stable");
  EXPECT_EQ(rows[10].find("0.6,0,8,8,"), std::string::npos) << rows[10];

  // One axis alone: the cells are those of a one-point sweep of each edited file.
  const auto alone =
      run_dcoupling({"sweep", (dir / "s.yaml").string(), "--vary", "noise.magnitude=0.2:0.6:0.4", "--trials",
                     "8", "--out", (dir / "alone").string(), "--figures", "none"});
  ASSERT_EQ(alone.exit_code, 0) << alone.err;
  const auto alone_rows = lines_of(read_file(dir / "alone/roa.csv"));
  ASSERT_EQ(alone_rows.size(), 3u);
  EXPECT_EQ(alone_rows[0], "noise.magnitude," + kCounts);
  for (const auto& [row, file] : {std::pair{1, "e1.yaml"}, std::pair{2, "e3.yaml"}}) {
    const auto one = run_dcoupling({"sweep", (dir / file).string(), "--rotations", "0:0:1", "--trials", "8",
                                    "--figures", "none", "--out", (dir / "r").string()});
    ASSERT_EQ(one.exit_code, 0) << one.err;
    EXPECT_EQ(split_first(alone_rows[static_cast<std::size_t>(row)]).second,
              split_first(lines_of(read_file(dir / "r/roa.csv"))[1]).second)
        << file;
  }
  // The figure's x axis is the key (the script is written with or without gnuplot).
  const auto drawn = run_dcoupling({"sweep", (dir / "s.yaml").string(), "--vary", "noise.magnitude=0:0.2:0.1",
                                    "--trials", "2", "--figures", "svg", "--out", (dir / "fig").string()});
  ASSERT_EQ(drawn.exit_code, 0) << drawn.err;
  EXPECT_NE(read_file(dir / "fig/roa.gp").find("set xlabel 'noise.magnitude'"), std::string::npos)
      << read_file(dir / "fig/roa.gp");
}

TEST(SweepVaryCli, TwoKeysMakeAGridPredictedCellByCellAndThreadsDoNotChangeTheBytes) {
  TempDir dir("vary");
  write_file(dir / "s.yaml", kScenario);
  auto args = [&](const std::string& threads) {
    return std::vector<std::string>{"sweep",     (dir / "s.yaml").string(),
                                    "--vary",    "controller.gain=-2:2:1",
                                    "--vary",    "noise.magnitude=0:0.2:0.1",
                                    "--trials",  "5",
                                    "--threads", threads,
                                    "--out",     (dir / ("t" + threads)).string()};
  };
  const auto one = run_dcoupling(args("1"));
  const auto two = run_dcoupling(args("2"));
  ASSERT_EQ(one.exit_code, 0) << one.err;
  ASSERT_EQ(two.exit_code, 0) << two.err;
  const std::string csv = read_file(dir / "t1/roa.csv");
  EXPECT_EQ(csv, read_file(dir / "t2/roa.csv"));
  EXPECT_EQ(list_files(dir / "t1"), std::vector<std::string>{"roa.csv"});  // two axes: the table only
  const auto rows = lines_of(csv);
  ASSERT_EQ(rows.size(), 1u + 5 * 3) << csv;
  EXPECT_EQ(rows[0], "controller.gain,noise.magnitude," + kCounts);
  const std::vector<std::string> gains = {"-2", "-1", "0", "1", "2"}, magnitudes = {"0", "0.1", "0.2"};
  for (std::size_t k = 0; k + 1 < rows.size(); ++k) {
    const std::string& row = rows[k + 1];
    const int gain = static_cast<int>(k / 3) - 2;
    // Oracle: C = gain I with the anchors where believed, so the loop's eigenvalue is the gain.
    const std::string verdict = gain < 0 ? "stable" : gain == 0 ? "marginal" : "unstable";
    EXPECT_EQ(row.rfind(gains[k / 3] + "," + magnitudes[k % 3] + ",5,", 0), 0u) << row;
    EXPECT_EQ(row.substr(row.rfind(',') + 1), verdict) << row;
    if (gain > 0)
      EXPECT_EQ(row.rfind(gains[k / 3] + "," + magnitudes[k % 3] + ",5,0,", 0), 0u) << row;  // none converges
  }
}

TEST(SweepVaryCli, AKeyTheFileDoesNotHaveIsCreatedAndReadByItsOwnReader) {
  TempDir dir("vary");
  write_file(dir / "s.yaml", kScenario);
  // anchor_error is absent: --vary writes anchor_error: {rotation: theta}; the verdict on C R^T.
  const auto r =
      run_dcoupling({"sweep", (dir / "s.yaml").string(), "--vary", "anchor_error.rotation=0:180:90",
                     "--trials", "2", "--figures", "none", "--out", (dir / "o").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = lines_of(read_file(dir / "o/roa.csv"));
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[1].substr(rows[1].rfind(',') + 1), "stable");
  EXPECT_EQ(rows[2].substr(rows[2].rfind(',') + 1), "marginal");
  EXPECT_EQ(rows[3], "180,2,0,2,0,1,0,unstable");
}

TEST(SweepVaryCli, BadKeysAndValuesAreLocatedAndExitTwoBeforeAnyTrial) {
  TempDir dir("vary");
  write_file(dir / "s.yaml", kScenario);
  const std::string s = (dir / "s.yaml").string();
  auto bad = [&](const std::vector<std::string>& extra, const std::string& message) {
    std::vector<std::string> args = {"sweep", s, "--trials", "2", "--out", (dir / "o").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    const auto r = run_dcoupling(args);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << "expected '" << message << "' in:\n" << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "o"));
  };
  // A value the key's own reader refuses, at the key's line and column, with the swept value.
  bad({"--vary", "noise.magnitude=-0.2:0.2:0.2"},
      s + ":6:36: noise.magnitude: expected a number >= 0, got -0.2 (at --vary noise.magnitude = -0.2)");
  // Only the last value is refused (the start lies beyond diverged_above = 1): still no trial runs.
  bad({"--vary", "simulation.diverged_above=3:1:-1"},
      s + ":5:13: agents[0].start: expected a start within simulation.diverged_above = 1 of the origin");
  bad({"--vary", "controller.gain=-1:0:1", "--vary", "noise.magnitude=0.1:-0.1:-0.2"},
      "(at --vary controller.gain = -1, noise.magnitude = -0.1)");
  // Unknown keys: the nearest known one, wherever the typo is.
  bad({"--vary", "noise.magnitud=0:0.1:0.1"}, "noise.magnitud: unknown key (did you mean 'magnitude'?)");
  bad({"--vary", "nois.magnitude=0:0.1:0.1"}, "nois: unknown key (did you mean 'noise'?)");
  // A known key the scenario refuses for its agent model.
  bad({"--vary", "agent_model.damping=0:1:1"}, "'damping' belongs to dynamics: double-integrator");
  // Not numbers.
  bad({"--vary", "noise.model=0:1:1"}, s + ":6:16: noise.model: expected a number (only numeric keys can be "
                                           "swept) (for --vary noise.model), got 'uniform'");
  bad({"--vary", "anchors=0:1:1"}, "anchors: expected a number (only numeric keys can be swept)");
  bad({"--vary", "agents[3].start[0]=0:1:1"}, "agents: expected a list with an item [3]");
  bad({"--vary", "noise.magnitude[0]=0:1:1"}, "noise.magnitude: expected a list, to take item [0]");
  bad({"--vary", "seed=1:3:1"}, "seed: expected a sweep parameter");
  // Malformed options.
  bad({"--vary", "noise..magnitude=0:1:1"}, "--vary: expected names joined by '.'");
  bad({"--vary", "noise..magnitude=0:1:1"}, "got 'noise..magnitude' (unexpected '.')");
  bad({"--vary", "noise.magnitude"}, "--vary: expected KEY=FROM:TO:STEP");
  bad({"--vary", "noise.magnitude=0:1"}, "--vary noise.magnitude: expected FROM:TO:STEP");
  bad({"--vary", "noise.magnitude=0:1:0.5", "--vary", "noise.magnitude=0:1:0.5"}, "expected each key once");
  bad({"--vary", "noise.magnitude=0:1:0.5", "--rotations", "0:90:90", "--perturbations", "0:1:1"},
      "expected at most two axes");
}

TEST(SweepVaryCli, ACheckpointKnowsItsKeysAndResumesOnlyTheSameSweep) {
  TempDir dir("vary");
  write_file(dir / "s.yaml", kScenario);
  auto args = [&](const std::string& vary) {
    return std::vector<std::string>{"sweep",        (dir / "s.yaml").string(),
                                    "--vary",       vary,
                                    "--trials",     "3",
                                    "--figures",    "none",
                                    "--checkpoint", (dir / "c.ckpt").string(),
                                    "--out",        (dir / "o").string()};
  };
  const auto first = run_dcoupling(args("noise.magnitude=0:0.2:0.1"));
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const std::string checkpoint = read_file(dir / "c.ckpt"), csv = read_file(dir / "o/roa.csv");
  const auto again = run_dcoupling(args("noise.magnitude=0:0.2:0.1"));
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.out.find("checkpoint: 3 of 3 points were done"), std::string::npos) << again.out;
  EXPECT_EQ(read_file(dir / "o/roa.csv"), csv);
  // Same number of points and the same values, another key; the same key with other values.
  for (const char* other : {"simulation.converged_below=0:0.2:0.1", "noise.magnitude=0:0.4:0.2"}) {
    const auto r = run_dcoupling(args(other));
    EXPECT_EQ(r.exit_code, 2) << other << "\n" << r.err;
    EXPECT_NE(r.err.find("c.ckpt:3:13: fingerprint: expected "), std::string::npos) << r.err;
    EXPECT_EQ(read_file(dir / "c.ckpt"), checkpoint);
    EXPECT_EQ(read_file(dir / "o/roa.csv"), csv);
  }
}

TEST(SweepVaryCli, FormationCellsAreTheSweepsOfTheEditedFiles) {
  TempDir dir("vary");
  const std::string formation =
      "task: formation\n"
      "formation: [[-5, -5], [5, -5], [5, 5], [-5, 5]]\n"
      "start: {perturbation: 0.1}\n"
      "controller: {law: distance-coupled, gain: GAIN}\n"
      "noise: {model: uniform, magnitude: 0.05}\n"
      "seed: 3\n"
      "simulation: {dt: 0.01, duration: 4, converged_below: 1.0e-4, diverged_above: 1.0e6}\n";
  auto with_gain = [&](const std::string& gain) {
    std::string s = formation;
    s.replace(s.find("GAIN"), 4, gain);
    return s;
  };
  write_file(dir / "f.yaml", with_gain("-5"));
  const auto vary = run_dcoupling({"sweep", (dir / "f.yaml").string(), "--vary", "controller.gain=-3:-1:2",
                                   "--perturbations", "1:3:2", "--trials", "4", "--figures", "none", "--out",
                                   (dir / "vary").string()});
  ASSERT_EQ(vary.exit_code, 0) << vary.err;
  const auto rows = lines_of(read_file(dir / "vary/roa.csv"));
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_EQ(rows[0], "controller.gain,perturbation," + kCounts);
  const std::vector<std::string> gains = {"-3", "-1"};
  for (std::size_t i = 0; i < gains.size(); ++i) {
    write_file(dir / "e.yaml", with_gain(gains[i]));
    const auto one = run_dcoupling({"sweep", (dir / "e.yaml").string(), "--perturbations", "1:3:2",
                                    "--trials", "4", "--figures", "none", "--out", (dir / "o").string()});
    ASSERT_EQ(one.exit_code, 0) << one.err;
    const auto expected = lines_of(read_file(dir / "o/roa.csv"));
    ASSERT_EQ(expected.size(), 3u);
    for (std::size_t j = 0; j < 2; ++j) {
      EXPECT_EQ(split_first(rows[1 + 2 * i + j]).first, gains[i]);
      EXPECT_EQ(split_first(rows[1 + 2 * i + j]).second, expected[1 + j])
          << "gain " << gains[i] << ", row " << j;
    }
  }
}

// The prediction column follows the sampled-data loop of each cell: with C = -5 I, exact
// anchors and one period of delay, z^2 - z + 5 T = 0 has its roots inside the unit circle
// iff 5 T < 1 (closed form, written here), so the verdict turns at T = 0.2 s.
TEST(SweepVaryCli, PredictionFollowsTheSampledLoopOfEachPeriod) {
  TempDir dir("vary_sampled");
  const auto r = run_dcoupling({"sweep", (source_dir() / "examples/homing_sampled.yaml").string(), "--vary",
                                "control.period=0.05:0.45:0.1", "--trials", "1", "--figures", "none",
                                "--quiet", "--out", (dir / "out").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = lines_of(read_file(dir / "out/roa.csv"));
  ASSERT_EQ(rows.size(), 6u);
  EXPECT_EQ(rows[0].rfind("control.period,trials,", 0), 0u) << rows[0];
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const double period = std::stod(rows[i].substr(0, rows[i].find(',')));
    const bool stable = 5.0 * period < 1.0;
    EXPECT_EQ(rows[i].substr(rows[i].rfind(',') + 1), stable ? "stable" : "unstable") << rows[i];
  }
}

TEST(SweepVaryCli, ASafetySweepReportsTheDeadlockAndCollisionRatesPerPoint) {
  // The exact, symmetric swap of four robots pins at the centre (every trial deadlocks at
  // radius 0.2); at radius 2.2 the discs overlap from the start (every trial collides).
  TempDir dir("vary-safety");
  write_file(
      dir / "s.yaml",
      "task: homing\n"
      "anchors: [[-6, -6], [6, -6], [6, 6], [-6, 6]]\n"
      "controller: {gain: -1}\n"
      "agents:\n"
      "  - {start: [2, 0], target: [-2, 0]}\n"
      "  - {start: [-2, 0], target: [2, 0]}\n"
      "  - {start: [0, 2], target: [0, -2]}\n"
      "  - {start: [0, -2], target: [0, 2]}\n"
      "agent_model: {max_speed: 1}\n"
      "simulation: {dt: 0.02, duration: 5, converged_below: 0.01}\n"
      "safety: {radius: 0.2, gamma: 5, boundary: [[-4, -4], [4, 4]], neighbours: 3, deadlock: {time: 1}}\n");
  auto args = [&] {
    return std::vector<std::string>{"sweep",        (dir / "s.yaml").string(),
                                    "--vary",       "safety.radius=0.2:2.2:2",
                                    "--trials",     "2",
                                    "--figures",    "none",
                                    "--checkpoint", (dir / "c.ckpt").string(),
                                    "--out",        (dir / "o").string()};
  };
  const auto r = run_dcoupling(args());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string csv = read_file(dir / "o/roa.csv");
  const auto rows = csv_rows(csv);
  ASSERT_EQ(rows.size(), 3u) << csv;
  EXPECT_EQ(rows[0], (std::vector<std::string>{"safety.radius", "trials", "converged", "diverged",
                                               "undecided", "diverged_fraction", "predicted_stable",
                                               "prediction", "deadlock_trials", "deadlock_rate",
                                               "collision_trials", "collision_rate"}));
  EXPECT_EQ(rows[1][0], "0.2");
  EXPECT_EQ(rows[1][8], "2");  // both trials deadlocked
  EXPECT_EQ(rows[1][9], "1");
  EXPECT_EQ(rows[1][10], "0");  // and never collided
  EXPECT_EQ(rows[1][11], "0");
  EXPECT_EQ(rows[2][0], "2.2");
  EXPECT_EQ(rows[2][10], "2");
  EXPECT_EQ(rows[2][11], "1");
  for (std::size_t i = 1; i < rows.size(); ++i)
    EXPECT_DOUBLE_EQ(std::stod(rows[i][9]), std::stod(rows[i][8]) / std::stod(rows[i][1]));
  const int deadlocked = std::stoi(rows[1][8]) + std::stoi(rows[2][8]);
  EXPECT_NE(r.out.find(", " + std::to_string(deadlocked) + "/4 deadlocked, 2/4 with a collision"),
            std::string::npos)
      << r.out;
  // The checkpoint keeps the three counts, and a rerun resumes the same table from it.
  const std::string checkpoint = read_file(dir / "c.ckpt");
  EXPECT_NE(checkpoint.find("\ncell 0 0 0 2 2 2 0\n"), std::string::npos) << checkpoint;
  const auto again = run_dcoupling(args());
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.out.find("checkpoint: 2 of 2 points were done"), std::string::npos) << again.out;
  EXPECT_EQ(read_file(dir / "o/roa.csv"), csv);
}
