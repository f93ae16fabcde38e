// `dcoupling export`: the generated header compiles as strict C99 (and C++), and its
// estimate and command, run as a separate C program, match the library: exact positions from
// exact ranges (homing), the library's per-agent estimate (formation), u = C (x - x_eq).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "cli_harness.hpp"
#include "dcoupling/core/random.hpp"
#include "dcoupling/io/scenario.hpp"
#include "dcoupling/sim/formation_simulation.hpp"

using namespace dcoupling::testing;
using dcoupling::Rng;
namespace fs = std::filesystem;

namespace {

// Reads "agent r_0 ... r_{p-1}" lines; prints the estimate then the command, full precision.
const char* kDriver = R"(#include <stdio.h>
#include "dc.h"
int main(void) {
  int agent, i;
  double ranges[DC_ANCHORS], x[DC_DIMENSION], u[DC_DIMENSION];
  while (scanf("%d", &agent) == 1) {
    for (i = 0; i < DC_ANCHORS; ++i)
      if (scanf("%lf", &ranges[i]) != 1) return 1;
    dc_estimate(ranges, x);
    dc_command(x, agent, u);
    for (i = 0; i < DC_DIMENSION; ++i) printf("%.17g ", x[i]);
    for (i = 0; i < DC_DIMENSION; ++i) printf("%.17g ", u[i]);
    printf("\n");
  }
  return 0;
}
)";

int shell(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Exports `scenario`, builds the driver with `compiler` and runs it on `input`; returns stdout.
std::string run_exported(const fs::path& scenario, const TempDir& dir, const std::string& input,
                         const std::string& compiler = "cc -std=c99 -x c") {
  const auto r = run_dcoupling({"export", scenario.string(), "--out", (dir / "dc.h").string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  write_file(dir / "driver.c", kDriver);
  write_file(dir / "input.txt", input);
  const std::string build = compiler + " -Wall -Wextra -pedantic -Werror -I" + dir.path().string() + " " +
                            (dir / "driver.c").string() + " -o " + (dir / "driver").string() + " 2>" +
                            (dir / "build.log").string();
  EXPECT_EQ(shell(build), 0) << build << "\n" << read_file(dir / "build.log");
  EXPECT_EQ(shell((dir / "driver").string() + " < " + (dir / "input.txt").string() + " > " +
                  (dir / "output.txt").string()),
            0);
  return read_file(dir / "output.txt");
}

std::vector<double> numbers(const std::string& line) {
  std::vector<double> v;
  std::istringstream s(line);
  for (double x; s >> x;) v.push_back(x);
  return v;
}

}  // namespace

TEST(ExportCli, HomingHeaderRecoversExactPositionsAndTheLibrarysCommand) {
  for (const char* name : {"homing.yaml", "homing_3d.yaml"}) {
    const fs::path scenario = source_dir() / "examples" / name;
    const dcoupling::io::Scenario s = dcoupling::io::load_scenario(scenario.string());
    const auto& h = s.homing;
    const Eigen::MatrixXd& anchors = h.believed_anchors;
    const int n = h.dimension(), agents = static_cast<int>(h.targets.cols());
    Rng rng(41, {static_cast<std::uint64_t>(n)});
    std::vector<Eigen::VectorXd> positions;
    std::ostringstream input;
    input.precision(17);
    for (int trial = 0; trial < 20; ++trial) {
      Eigen::VectorXd x(n);
      for (int i = 0; i < n; ++i) x[i] = rng.uniform(-20, 20);
      positions.push_back(x);
      input << trial % agents;
      for (Eigen::Index i = 0; i < anchors.cols(); ++i) input << " " << (x - anchors.col(i)).norm();
      input << "\n";
    }
    TempDir dir("export");
    std::istringstream lines(run_exported(scenario, dir, input.str()));
    int checked = 0;
    for (std::string line; std::getline(lines, line); ++checked) {
      const auto v = numbers(line);
      ASSERT_EQ(v.size(), static_cast<std::size_t>(2 * n)) << line;
      const Eigen::VectorXd& x = positions.at(static_cast<std::size_t>(checked));
      const Eigen::VectorXd estimate = Eigen::Map<const Eigen::VectorXd>(v.data(), n);
      const Eigen::VectorXd command = Eigen::Map<const Eigen::VectorXd>(v.data() + n, n);
      // Exact ranges to the believed anchors: the estimate is the position itself.
      EXPECT_LT((estimate - x).norm(), 1e-9) << name << " trial " << checked;
      const Eigen::VectorXd expected = h.gain * (estimate - h.targets.col(checked % agents));
      EXPECT_LT((command - expected).norm(), 1e-12 * std::max(1.0, expected.norm())) << name;
    }
    EXPECT_EQ(checked, 20) << name;
  }
}

TEST(ExportCli, FormationHeaderMatchesTheLibrarysPerAgentEstimate) {
  const fs::path scenario = source_dir() / "examples" / "formation.yaml";
  const dcoupling::io::Scenario s = dcoupling::io::load_scenario(scenario.string());
  const dcoupling::FormationProblem problem = dcoupling::prepare_formation(s.formation);
  const auto& law = std::get<dcoupling::DistanceCoupledFormation>(problem.controller);
  const int n = law.dimension(), m = law.agent_count();
  Rng rng(42);
  Eigen::MatrixXd X(n, m);
  for (int k = 0; k < m; ++k)
    for (int i = 0; i < n; ++i) X(i, k) = rng.uniform(-30, 30);
  std::ostringstream input;
  input.precision(17);
  std::vector<Eigen::VectorXd> ranges;
  for (int k = 0; k < m; ++k) {
    Eigen::VectorXd d(m);
    for (int j = 0; j < m; ++j) d[j] = j == k ? 0.0 : (X.col(k) - X.col(j)).norm() + rng.uniform(-0.5, 0.5);
    ranges.push_back(d);
    input << k;
    for (int j = 0; j < m; ++j) input << " " << d[j];
    input << "\n";
  }
  TempDir dir("export");
  // Also as C++: the header is meant to be included from either.
  for (const std::string compiler : {"cc -std=c99 -x c", "c++ -std=c++17 -x c++"}) {
    std::istringstream lines(run_exported(scenario, dir, input.str(), compiler));
    int k = 0;
    for (std::string line; std::getline(lines, line); ++k) {
      const auto v = numbers(line);
      ASSERT_EQ(v.size(), static_cast<std::size_t>(2 * n)) << line;
      Eigen::VectorXd expected(n);
      law.estimate_agent(ranges.at(static_cast<std::size_t>(k)), expected);
      const Eigen::VectorXd estimate = Eigen::Map<const Eigen::VectorXd>(v.data(), n);
      EXPECT_LT((estimate - expected).norm(), 1e-12 * std::max(1.0, expected.norm())) << compiler << " agent " << k;
      const Eigen::VectorXd command = Eigen::Map<const Eigen::VectorXd>(v.data() + n, n);
      const Eigen::VectorXd expected_command = law.gain() * (estimate - law.target().col(k));
      EXPECT_LT((command - expected_command).norm(), 1e-12 * std::max(1.0, expected_command.norm())) << compiler;
    }
    EXPECT_EQ(k, m) << compiler;
  }
}

TEST(ExportCli, StandardOutputCarriesTheSameHeader) {
  TempDir dir("export");
  const std::string scenario = (source_dir() / "examples" / "homing.yaml").string();
  const auto to_file = run_dcoupling({"export", scenario, "--out", (dir / "dc.h").string(), "--prefix", "uwb_tag"});
  ASSERT_EQ(to_file.exit_code, 0) << to_file.err;
  const auto to_stdout = run_dcoupling({"export", scenario, "--prefix", "uwb_tag"});
  ASSERT_EQ(to_stdout.exit_code, 0) << to_stdout.err;
  EXPECT_EQ(to_stdout.out, read_file(dir / "dc.h"));
  EXPECT_NE(to_stdout.out.find("static inline void uwb_tag_estimate("), std::string::npos);
  EXPECT_NE(to_stdout.out.find("#define UWB_TAG_ANCHORS 3"), std::string::npos);
}

TEST(ExportCli, RefusesTheGradientLawAndBadPrefixesWritingNothing) {
  TempDir dir("export");
  const auto gradient =
      run_dcoupling({"export", (source_dir() / "examples" / "formation_gradient.yaml").string(), "--out",
                     (dir / "dc.h").string()});
  EXPECT_EQ(gradient.exit_code, 2);
  EXPECT_NE(gradient.err.find("formation_gradient.yaml:"), std::string::npos) << gradient.err;
  EXPECT_NE(gradient.err.find(": controller.law: expected law: distance-coupled"), std::string::npos) << gradient.err;
  EXPECT_NE(gradient.err.find("got 'gradient'"), std::string::npos) << gradient.err;
  const auto prefix = run_dcoupling({"export", (source_dir() / "examples" / "homing.yaml").string(), "--out",
                                     (dir / "dc.h").string(), "--prefix", "9lives"});
  EXPECT_EQ(prefix.exit_code, 2);
  EXPECT_NE(prefix.err.find("--prefix: expected a C identifier"), std::string::npos) << prefix.err;
  EXPECT_NE(prefix.err.find("got '9lives'"), std::string::npos) << prefix.err;
  EXPECT_TRUE(list_files(dir.path()).empty());
}
