// End to end: `dcoupling run` / `dcoupling check` on the formation examples write the
// documented files, columns and keys (docs/scenarios.md); bad input exits 2 with a located message.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_harness.hpp"

using namespace dcoupling::testing;
namespace fs = std::filesystem;

namespace {

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream s(text);
  for (std::string line; std::getline(s, line);) out.push_back(line);
  return out;
}

std::string example(const std::string& name) { return (source_dir() / "examples" / name).string(); }

void expect_formation_outputs(const fs::path& out, bool with_estimates, const nlohmann::json& s) {
  // summary.json: the contract's keys.
  for (const char* key : {"task", "status", "steps", "time", "final_W", "final", "aligned", "alignment",
                          "law", "initial_W", "start", "target", "seed", "max_distance_error"})
    EXPECT_TRUE(s.contains(key)) << "summary.json lacks '" << key << "'";
  EXPECT_EQ(s["task"], "formation");
  EXPECT_EQ(s["status"], "converged");
  EXPECT_LT(s["final_W"].get<double>(), 1e-6);
  ASSERT_EQ(s["final"].size(), 4u);
  ASSERT_EQ(s["aligned"].size(), 4u);
  for (std::size_t k = 0; k < 4; ++k)
    for (std::size_t i = 0; i < 2; ++i)
      EXPECT_NEAR(s["aligned"][k][i].get<double>(), s["target"][k][i].get<double>(), 1e-5);
  const auto& R = s["alignment"]["rotation"];
  EXPECT_NEAR(R[0][0].get<double>() * R[1][1].get<double>() - R[0][1].get<double>() * R[1][0].get<double>(),
              1.0, 1e-12);

  // trajectory.csv: one row per agent per sample; metrics.csv: t,W per sample.
  const auto trajectory = lines(read_file(out / "trajectory.csv"));
  const auto metrics = lines(read_file(out / "metrics.csv"));
  ASSERT_FALSE(trajectory.empty());
  ASSERT_FALSE(metrics.empty());
  EXPECT_EQ(trajectory[0], with_estimates ? "t,agent,x,y,est_x,est_y" : "t,agent,x,y");
  EXPECT_EQ(metrics[0], "t,W");
  const std::size_t samples = metrics.size() - 1;
  EXPECT_EQ(samples,
            static_cast<std::size_t>(s["steps"].get<int>()) + 1);  // record_every 1, plus the final state
  EXPECT_EQ(trajectory.size() - 1, 4 * samples);
  EXPECT_EQ(trajectory[1].rfind("0,0,", 0), 0u);
  // Streamed in time order: row i is agent i mod 4 at sample i / 4, times increasing.
  double previous_t = -1.0;
  for (std::size_t i = 1; i < trajectory.size(); ++i) {
    const std::string& row = trajectory[i];
    const std::size_t c1 = row.find(','), c2 = row.find(',', c1 + 1);
    const double t = std::stod(row.substr(0, c1));
    const int agent = std::stoi(row.substr(c1 + 1, c2 - c1 - 1));
    ASSERT_EQ(agent, static_cast<int>((i - 1) % 4)) << "row " << i;
    if (agent == 0)
      ASSERT_GT(t, previous_t) << "row " << i;
    else
      ASSERT_EQ(t, previous_t) << "row " << i;
    previous_t = t;
  }
  const std::string last = metrics.back();
  EXPECT_NEAR(std::stod(last.substr(last.find(',') + 1)), s["final_W"].get<double>(), 1e-15);
  EXPECT_NEAR(std::stod(last.substr(0, last.find(','))), s["time"].get<double>(), 1e-12);
}

}  // namespace

TEST(FormationCli, RunDistanceCoupledExampleWritesTheContract) {
  TempDir dir("formation");
  const auto r = run_dcoupling({"run", example("formation.yaml"), "--out", dir.path().string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("formation (distance-coupled): converged"), std::string::npos) << r.out;
  const auto s = nlohmann::json::parse(read_file(dir / "summary.json"));
  expect_formation_outputs(dir.path(), true, s);
  EXPECT_EQ(s["law"], "distance-coupled");
  EXPECT_TRUE(s["linearization"]["locally_stable"].get<bool>());
}

TEST(FormationCli, RunGradientExampleWritesTheContractFromTheSameStart) {
  TempDir g("formation"), d("formation");
  const auto rg = run_dcoupling({"run", example("formation_gradient.yaml"), "--out", g.path().string()});
  ASSERT_EQ(rg.exit_code, 0) << rg.err;
  const auto s = nlohmann::json::parse(read_file(g / "summary.json"));
  expect_formation_outputs(g.path(), false, s);
  EXPECT_EQ(s["law"], "gradient");
  EXPECT_EQ(s["controller"]["rigidity_rank"], s["controller"]["rigid_rank"]);

  const auto rd = run_dcoupling({"run", example("formation.yaml"), "--out", d.path().string()});
  ASSERT_EQ(rd.exit_code, 0) << rd.err;
  const auto sd = nlohmann::json::parse(read_file(d / "summary.json"));
  EXPECT_EQ(s["start"], sd["start"]) << "both laws must start from the same X(0)";
}

TEST(FormationCli, CheckDescribesAFormationScenario) {
  const auto r = run_dcoupling({"check", example("formation.yaml")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("valid formation scenario"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("locally stable"), std::string::npos) << r.out;
  const auto g = run_dcoupling({"check", example("formation_gradient.yaml")});
  ASSERT_EQ(g.exit_code, 0) << g.err;
  EXPECT_NE(g.out.find("infinitesimally rigid"), std::string::npos) << g.out;
}

TEST(FormationCli, PositiveDistanceCoupledGainIsAcceptedAndFlagged) {
  TempDir dir("formation");
  write_file(dir / "unstable.yaml",
             "task: formation\n"
             "formation: [[0, 0], [10, 0], [10, 10], [0, 10]]\n"
             "start: {perturbation: 1}\n"
             "controller: {gain: 5}\n");
  const auto r = run_dcoupling({"run", (dir / "unstable.yaml").string(), "--out", (dir / "out").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("expect divergence"), std::string::npos) << r.err;
  const auto s = nlohmann::json::parse(read_file(dir / "out" / "summary.json"));
  EXPECT_EQ(s["status"], "diverged");
  const std::string csv = read_file(dir / "out" / "trajectory.csv");
  EXPECT_EQ(csv.find("nan"), std::string::npos);
  EXPECT_EQ(csv.find("inf"), std::string::npos);
}

TEST(FormationCli, BadFormationInputExitsTwoWithALocatedMessage) {
  TempDir dir("formation");
  write_file(dir / "negative.yaml",
             "task: formation\n"
             "formation: [[0, 0], [10, 0], [10, 10], [0, 10]]\n"
             "start: {perturbation: 1}\n"
             "controller: {law: gradient, gain: -5}\n");
  auto r = run_dcoupling({"run", (dir / "negative.yaml").string(), "--out", (dir / "o").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("negative.yaml:4:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("controller.gain: expected k > 0"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "o"));

  write_file(dir / "typo.yaml",
             "task: formation\n"
             "formaton: [[0, 0], [10, 0], [10, 10], [0, 10]]\n"
             "start: {perturbation: 1}\n"
             "controller: {gain: -5}\n");
  r = run_dcoupling({"check", (dir / "typo.yaml").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("typo.yaml:2:1: formaton"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("did you mean 'formation'"), std::string::npos) << r.err;

  write_file(dir / "collinear.yaml",
             "task: formation\n"
             "formation: [[0, 0], [1, 1], [2, 2]]\n"
             "start: {perturbation: 1}\n"
             "controller: {gain: -5}\n");
  r = run_dcoupling({"check", (dir / "collinear.yaml").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("collinear.yaml:2:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("collinear"), std::string::npos) << r.err;
}
