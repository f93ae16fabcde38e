// Every kind of bad scenario gets `FILE:LINE:COL: key.path: expected ..., got ...`, exit
// code 2, and no output written (through the real binary).
#include <gtest/gtest.h>

#include <regex>

#include "cli_harness.hpp"

using namespace dcoupling::testing;
namespace fs = std::filesystem;

namespace {

struct BadCase {
  const char* name;
  std::string yaml;
  std::string key;       // key path the message must name
  int line;              // line it must point at
  std::string fragment;  // part of the expected/got text
};

const std::string kHead = "task: homing\n";
const std::string kAnchors = "anchors: [[-5, -5], [5, -5], [0, 5]]\n";
const std::string kController = "controller: {gain: -5}\n";
const std::string kAgents = "agents:\n  - {start: [3, 4], target: [0, 0]}\n";

std::vector<BadCase> bad_cases() {
  return {
      {"unknown_top_key", kHead + kAnchors + kController + kAgents + "simulaton: {dt: 0.1}\n", "simulaton", 6,
       "did you mean 'simulation'"},
      {"unknown_nested_key", kHead + kAnchors + "controller: {gian: -5}\n" + kAgents, "controller.gian", 3,
       "did you mean 'gain'"},
      {"wrong_type", kHead + kAnchors + "controller: {gain: fast}\n" + kAgents, "controller.gain", 3,
       "expected a number, got 'fast'"},
      {"anchor_wrong_length", kHead + "anchors: [[-5, -5], [5, -5, 1], [0, 5]]\n" + kController + kAgents,
       "anchors[1]", 2, "expected a point of 2 coordinates, got a list of 3 items"},
      {"start_wrong_length", kHead + kAnchors + kController + "agents:\n  - {start: [3, 4, 5]}\n",
       "agents[0].start", 5, "expected a list of 2 numbers"},
      {"too_few_anchors", kHead + "anchors: [[-5, -5], [5, -5]]\n" + kController + kAgents, "anchors", 2,
       "at least n + 1 = 3"},
      {"no_agents", kHead + kAnchors + kController + "agents: []\n", "agents", 4, "at least 1 agent"},
      {"collinear_anchors", kHead + "anchors: [[0, 0], [1, 1], [2, 2]]\n" + kController + kAgents, "anchors",
       2, "collinear"},
      {"repeated_anchors", kHead + "anchors: [[0, 0], [1, 0], [0, 1], [1, 0]]\n" + kController + kAgents,
       "anchors", 2, "anchors[1] and anchors[3]"},
      {"non_finite", kHead + kAnchors + kController + "agents:\n  - {start: [.nan, 4]}\n",
       "agents[0].start[0]", 5, "expected a finite number"},
      {"infinite", kHead + "anchors: [[-5, -5], [5, .inf], [0, 5]]\n" + kController + kAgents,
       "anchors[1][1]", 2, "expected a finite number"},
      {"huge_number", kHead + "anchors: [[-5, -5], [5, 1e999], [0, 5]]\n" + kController + kAgents,
       "anchors[1][1]", 2, "expected a finite number"},
      {"dt_zero", kHead + kAnchors + kController + kAgents + "simulation: {dt: 0}\n", "simulation.dt", 6,
       "expected a number > 0, got 0"},
      {"dt_negative", kHead + kAnchors + kController + kAgents + "simulation: {dt: -0.1}\n", "simulation.dt",
       6, "expected a number > 0"},
      {"duration_zero", kHead + kAnchors + kController + kAgents + "simulation: {duration: 0}\n",
       "simulation.duration", 6, "expected a number > 0"},
      {"too_many_steps",
       kHead + kAnchors + kController + kAgents + "simulation: {dt: 1.0e-9, duration: 1.0e6}\n",
       "simulation.duration", 6, "steps of dt"},
      {"gain_matrix_wrong_size",
       kHead + kAnchors + "controller: {gain: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}\n" + kAgents,
       "controller.gain", 3, "2x2 matrix"},
      {"gain_row_wrong_size", kHead + kAnchors + "controller:\n  gain: [[-1, 0], [0]]\n" + kAgents,
       "controller.gain[1]", 4, "a row of 2 numbers"},
      {"negative_noise",
       kHead + kAnchors + kController + kAgents + "noise: {model: uniform, magnitude: -1}\n",
       "noise.magnitude", 6, "expected a number >= 0, got -1"},
      {"unknown_noise_model",
       kHead + kAnchors + kController + kAgents + "noise: {model: pink, magnitude: 1}\n", "noise.model", 6,
       "one of none, uniform, gaussian"},
      {"yaml_syntax", kHead + "anchors: [[-5, -5], [5, -5], [0, 5]\n" + kController + kAgents, "", 3,
       "YAML syntax"},
      {"missing_task", kAnchors + kController + kAgents, "task", 1, "required"},
      {"unknown_task", "task: dancing\n" + kAnchors + kController + kAgents, "task", 1, "expected one of"},
      {"negative_seed", kHead + kAnchors + kController + kAgents + "seed: -3\n", "seed", 6, "integer >= 0"},
      {"pairs_out_of_range", kHead + kAnchors + "controller: {gain: -5, pairs: [[0, 1], [1, 7]]}\n" + kAgents,
       "controller.pairs[1][1]", 3, "anchor index in [0, 2]"},
      {"pairs_rank_deficient", kHead + kAnchors + "controller: {gain: -5, pairs: [[0, 1]]}\n" + kAgents,
       "controller.pairs", 3, "rank-deficient"},
      {"singular_anchor_matrix",
       kHead + kAnchors + kController + kAgents + "anchor_error: {matrix: [[1, 2], [2, 4]]}\n",
       "anchor_error.matrix", 6, "invertible"},
      {"rotation_and_matrix",
       kHead + kAnchors + kController + kAgents + "anchor_error: {rotation: 10, matrix: [[1, 0], [0, 1]]}\n",
       "anchor_error.matrix", 6, "not both"},
      {"not_a_mapping", "- just\n- a list\n", "", 1, "a mapping of scenario keys"},
      {"empty_file", "", "", 0, "a mapping of scenario keys"},
  };
}

}  // namespace

TEST(BadInputCli, EveryCaseNamesFileLineKeyAndExitsTwoWritingNothing) {
  for (const auto& c : bad_cases()) {
    SCOPED_TRACE(c.name);
    TempDir dir("badinput");
    const fs::path scenario = dir / (std::string(c.name) + ".yaml");
    write_file(scenario, c.yaml);
    for (const char* verb : {"run", "check"}) {
      std::vector<std::string> args{verb, scenario.string()};
      if (std::string(verb) == "run") args.insert(args.end(), {"--out", (dir / "out").string()});
      const auto r = run_dcoupling(args);
      EXPECT_EQ(r.exit_code, 2) << verb << ": " << r.err;
      std::string location = scenario.string() + (c.line > 0 ? ":" + std::to_string(c.line) + ":" : ":");
      EXPECT_NE(r.err.find(location), std::string::npos)
          << verb << " expected location " << location << " in: " << r.err;
      if (!c.key.empty()) EXPECT_NE(r.err.find(": " + c.key + ": "), std::string::npos) << r.err;
      EXPECT_NE(r.err.find(c.fragment), std::string::npos) << r.err;
      EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
      EXPECT_FALSE(fs::exists(dir / "out")) << "output written for a bad scenario";
    }
  }
}
