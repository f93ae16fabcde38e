// `dcoupling view` through the real binary: the page's inline data against hand-written folders
// (what the browser tests in tests/viewer draw), thinning, and bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <nlohmann/json.hpp>

#include "cli_harness.hpp"

using namespace dcoupling::testing;
namespace fs = std::filesystem;

namespace {

// The text of <script ... id="ID">...</script> in the page.
std::string script_text(const std::string& html, const std::string& id) {
  const std::string open = "id=\"" + id + "\">";
  const auto at = html.find(open);
  if (at == std::string::npos) return {};
  const auto begin = at + open.size();
  return html.substr(begin, html.find("</script>", begin) - begin);
}

std::string unbase64(const std::string& text) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  std::string out;
  unsigned bits = 0;
  int count = 0;
  for (char c : text) {
    const int v = value(c);
    if (v < 0) continue;
    bits = (bits << 6) | static_cast<unsigned>(v);
    count += 6;
    if (count >= 8) {
      count -= 8;
      out += static_cast<char>((bits >> count) & 0xff);
    }
  }
  return out;
}

template <class T>
std::vector<T> decode(const std::string& html, const std::string& id) {
  const std::string bytes = unbase64(script_text(html, id));
  std::vector<T> values(bytes.size() / sizeof(T));
  std::memcpy(values.data(), bytes.data(), values.size() * sizeof(T));
  return values;
}

// Two homing agents written as `run` streams them: time order, agent 1 stops after t = 0.1.
void write_homing_folder(const fs::path& dir) {
  fs::create_directories(dir);
  write_file(dir / "trajectory.csv",
             "t,agent,x,y,est_x,est_y\n"
             "0,0,3,4,3.5,4.5\n0,1,-6,2,-6.5,2.5\n"
             "0.1,0,2.5,3.25,3,3.75\n0.1,1,-5,1.5,-5.5,2\n"
             "0.2,0,2,2.5,2.5,3\n"
             "0.3,0,1.5,1.75,2,2.25\n");
  write_file(dir / "metrics.csv", "t,agent,V\n0,0,25\n0,1,40\n0.1,0,16\n0.1,1,29\n0.2,0,9\n0.3,0,4\n");
  write_file(
      dir / "summary.json",
      R"({"task": "homing", "dimension": 2, "status": "converged", "anchors": [[-5, -5], [5, -5], [0, 5]],
                 "agents": [{"target": [0, 0], "equilibrium": [0, 0]}, {"target": [1, -1], "equilibrium": [1, -1]}]})");
}

// The page's states: value = lo + code * step per (agent, channel), code 65535 missing.
struct States {
  std::vector<std::uint16_t> codes;
  std::vector<double> scales;
  std::size_t agents = 0, width = 0;
  double operator()(std::size_t f, std::size_t k, std::size_t c) const {
    const std::uint16_t q = codes[(f * agents + k) * width + c];
    if (q == 65535) return std::nan("");
    return scales[2 * (k * width + c)] + q * scales[2 * (k * width + c) + 1];
  }
  /// Half a code step: the most a value may be off.
  double tolerance(std::size_t k, std::size_t c) const {
    return 0.5 * scales[2 * (k * width + c) + 1] + 1e-12;
  }
};

States states_of(const std::string& html, std::size_t agents, std::size_t width) {
  return {decode<std::uint16_t>(html, "dcv-states"), decode<double>(html, "dcv-scales"), agents, width};
}

}  // namespace

TEST(ViewCli, RunPageHoldsEveryRecordedValueAndHoldsAStoppedAgent) {
  TempDir dir("view-run");
  write_homing_folder(dir / "run");
  const auto r = run_dcoupling({"view", (dir / "run").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string html = read_file(dir / "run" / "view.html");
  const auto meta = nlohmann::json::parse(script_text(html, "dcv-meta"));
  EXPECT_EQ(meta["kind"], "run");
  EXPECT_EQ(meta["agents"], 2);
  EXPECT_EQ(meta["frames"], 4);
  EXPECT_EQ(meta["channels"], nlohmann::json({"x", "y", "est_x", "est_y"}));
  EXPECT_EQ(meta["anchors"], nlohmann::json::parse("[[-5, -5], [5, -5], [0, 5]]"));
  EXPECT_EQ(decode<double>(html, "dcv-times"), (std::vector<double>{0, 0.1, 0.2, 0.3}));
  const States at = states_of(html, 2, 4);  // [frame][agent][channel]
  ASSERT_EQ(at.codes.size(), 4u * 2 * 4);
  ASSERT_EQ(at.scales.size(), 2u * 4 * 2);
  // Each (agent, channel) on its own range: agent 0's x runs over [1.5, 3] in 65534 steps.
  EXPECT_EQ(at.scales[0], 1.5);
  EXPECT_DOUBLE_EQ(at.scales[1], 1.5 / 65534);
  EXPECT_EQ(at(0, 0, 0), 3.0) << "the ends of a range are exact";
  EXPECT_NEAR(at(1, 0, 0), 2.5, at.tolerance(0, 0));
  EXPECT_NEAR(at(1, 0, 3), 3.75, at.tolerance(0, 3));
  EXPECT_NEAR(at(3, 0, 1), 1.75, at.tolerance(0, 1));
  EXPECT_NEAR(at.tolerance(0, 1), 2.25 / 131068, 1e-11) << "y over [1.75, 4]: within 1/131068 of it";
  // Agent 1 has no rows after t = 0.1: the page holds its last position there.
  EXPECT_EQ(at(2, 1, 0), -5.0);
  EXPECT_EQ(at(3, 1, 1), 1.5);
  EXPECT_EQ(at(3, 1, 2), -5.5);
  const auto metric = decode<float>(html, "dcv-metric");  // [frame][agent]
  EXPECT_EQ(metric, (std::vector<float>{25, 40, 16, 29, 9, 29, 4, 29}));
  // Self-contained: nothing the browser would fetch.
  for (const char* external : {"<script src", "<link", "http://", "https://", "@import", "url("})
    EXPECT_EQ(html.find(external), std::string::npos) << external;
}

TEST(ViewCli, FramesAreThinnedEvenlyToTheBudgetKeepingTheFirstAndLast) {
  TempDir dir("view-thin");
  std::string trajectory = "t,agent,x,y\n", metrics = "t,W\n";
  for (int i = 0; i <= 1000; ++i) {
    const std::string t = std::to_string(i) + ".5";
    trajectory += t + ",0," + std::to_string(i) + ",0\n" + t + ",1,0," + std::to_string(-i) + "\n";
    metrics += t + "," + std::to_string(i) + "\n";
  }
  fs::create_directories(dir / "f");
  write_file(dir / "f" / "trajectory.csv", trajectory);
  write_file(dir / "f" / "metrics.csv", metrics);
  // 2 agents x 2 channels + W: 5 numbers a frame; 1000 numbers: 200 frames of the 1001.
  const auto r = run_dcoupling(
      {"view", (dir / "f").string(), "--out", (dir / "f.html").string(), "--max-values", "1000"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string html = read_file(dir / "f.html");
  const auto meta = nlohmann::json::parse(script_text(html, "dcv-meta"));
  EXPECT_EQ(meta["task"], "formation") << "metrics.csv's W says so when there is no summary.json";
  EXPECT_EQ(meta["recorded_steps"], 1001);
  ASSERT_EQ(meta["frames"], 200);
  const auto times = decode<double>(html, "dcv-times");
  const States states = states_of(html, 2, 2);
  const auto metric = decode<float>(html, "dcv-metric");
  ASSERT_EQ(times.size(), 200u);
  EXPECT_EQ(times.front(), 0.5);
  EXPECT_EQ(times.back(), 1000.5);
  for (std::size_t f = 0; f < times.size(); ++f) {
    const double index = std::round(static_cast<double>(f) * 1000.0 / 199.0);
    ASSERT_EQ(times[f], index + 0.5) << f;
    EXPECT_NEAR(states(f, 0, 0), index, states.tolerance(0, 0)) << "agent 0's x at frame " << f;
    EXPECT_NEAR(states(f, 1, 1), -index, states.tolerance(1, 1)) << "agent 1's y at frame " << f;
    EXPECT_EQ(metric[f], static_cast<float>(index));
  }
}

TEST(ViewCli, SweepPageCarriesTheTable) {
  TempDir dir("view-sweep");
  fs::create_directories(dir / "s");
  write_file(
      dir / "s" / "roa.csv",
      "rotation_deg,trials,converged,diverged,undecided,diverged_fraction,predicted_stable,prediction\n"
      "0,4,4,0,0,0,1,stable\n90,4,1,3,0,0.75,0,marginal\n180,4,0,4,0,1,0,unstable\n");
  const auto r = run_dcoupling({"view", (dir / "s").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto meta = nlohmann::json::parse(script_text(read_file(dir / "s" / "view.html"), "dcv-meta"));
  EXPECT_EQ(meta["kind"], "sweep");
  EXPECT_EQ(meta["columns"][0]["name"], "rotation_deg");
  EXPECT_EQ(meta["columns"][5]["values"], nlohmann::json::parse("[0, 0.75, 1]"));
  EXPECT_EQ(meta["columns"][7]["values"], nlohmann::json::parse(R"(["stable", "marginal", "unstable"])"));
}

TEST(ViewCli, BadNumberIsLocatedAndNoPageIsWritten) {
  TempDir dir("view-bad");
  write_homing_folder(dir / "run");
  write_file(dir / "run" / "trajectory.csv", "t,agent,x,y\n0,0,1,2\n0.1,0,1,abc\n");
  const auto r = run_dcoupling({"view", (dir / "run").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("trajectory.csv:3:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("y: expected a number, got 'abc'"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "run" / "view.html"));
  for (const auto& name : list_files(dir / "run"))
    EXPECT_EQ(name.find(".partial"), std::string::npos) << name;
}

TEST(ViewCli, FolderWithoutOutputsSaysWhatItLookedFor) {
  TempDir dir("view-empty");
  fs::create_directories(dir / "nothing");
  const auto r = run_dcoupling({"view", (dir / "nothing").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("trajectory.csv (run), roa.csv (sweep) or report.json (reproduce)"), std::string::npos)
      << r.err;
  const auto missing = run_dcoupling({"view", (dir / "absent").string()});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("no such folder"), std::string::npos) << missing.err;
}
