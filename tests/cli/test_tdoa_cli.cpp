// `dcoupling locate --tdoa` and `locate --simulate` through the real binary: exact recovery from
// a synthetic TDoA file, simulated differences from the shipped static recording's truth located
// single-epoch and tracked, and every malformed-input case (located message, exit 2, no output).
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <nlohmann/json.hpp>

#include "cli_harness.hpp"
#include "dcoupling/io/number_format.hpp"

using namespace dcoupling::testing;
using dcoupling::io::format_number;

namespace {

std::string data(const std::string& name) { return (source_dir() / ("data/uwb-planar/" + name)).string(); }

const char* const kAnchors = "anchor_id,x,y\nA,-3.5,3\nB,0,3\nC,3.5,3\nD,3.5,0\nE,3.5,-3\nF,0,-3\n";

Eigen::MatrixXd anchors_matrix() {
  Eigen::MatrixXd a(2, 6);
  a << -3.5, 0, 3.5, 3.5, 3.5, 0, 3, 3, 3, 0, -3, -3;
  return a;
}

// Exact differences in a chain A-B, B-C, ... for a few positions of two tags.
std::string exact_tdoa_file() {
  const Eigen::MatrixXd a = anchors_matrix();
  const char* ids = "ABCDEF";
  std::string text = "t,epoch,anchor_a,anchor_b,tag_id,tdoa,gt_x,gt_y\n";
  for (int epoch = 0; epoch < 5; ++epoch)
    for (int tag = 0; tag < 2; ++tag) {
      const Eigen::Vector2d x(-1.0 + 0.5 * epoch, 0.3 - 0.7 * tag);
      for (int j = 1; j < 6; ++j) {
        const double m = (x - a.col(j)).norm() - (x - a.col(j - 1)).norm();
        text += format_number(0.1 * epoch) + "," + std::to_string(epoch) + "," + ids[j - 1] + "," + ids[j] +
                ",t" + std::to_string(tag) + "," + format_number(m) + "," + format_number(x.x()) + "," +
                format_number(x.y()) + "\n";
      }
    }
  return text;
}

}  // namespace

TEST(TdoaCli, ExactDifferencesRecoverEveryPositionTo1e9) {
  const TempDir dir("tdoa_exact");
  write_file(dir / "anchors.csv", kAnchors);
  write_file(dir / "tdoa.csv", exact_tdoa_file());
  const CommandResult r = run_dcoupling({"locate", "--anchors", (dir / "anchors.csv").string(), "--ranges",
                                         (dir / "tdoa.csv").string(), "--tdoa", "--refine", "--summary",
                                         (dir / "s.json").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = csv_rows(r.out);
  ASSERT_EQ(rows.size(), 11u);
  EXPECT_EQ(r.out.substr(0, r.out.find('\n')),
            "t,epoch,tag_id,x,y,x_linear,y_linear,cov_xx,cov_xy,cov_yy,rejected,robust,rejected_anchors,err,"
            "err_linear");
  for (std::size_t i = 1; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i][11], "consistent") << r.out;
    EXPECT_LT(std::stod(rows[i][13]), 1e-9) << r.out;
    EXPECT_LT(std::stod(rows[i][14]), 1e-8) << r.out;  // the linear estimate alone is exact too
  }
  const auto summary = nlohmann::json::parse(read_file(dir / "s.json"));
  EXPECT_EQ(summary["measurements"], "tdoa");
  EXPECT_EQ(summary["fixes"]["located"], 10);
  EXPECT_NE(r.err.find("TDoA"), std::string::npos);
}

TEST(TdoaCli, SimulatedDifferencesFromTheRecordingsTruthLocateAndTrack) {
  const TempDir dir("tdoa_sim");
  // Static poses (one epoch each) for single-epoch fixes, the moving trolley's first 300 epochs for the
  // track.
  for (const std::string mode : {"single", "track"}) {
    SCOPED_TRACE(mode);
    std::vector<std::string> simulate{
        "locate",           "--anchors", data("anchors.csv"), "--simulate", "tdoa",
        "--simulate-sigma", "0.05",      "--inject-nlos",     "0.05",       "--ranges"};
    simulate.push_back(data(mode == "single" ? "static_0814_ranges.csv" : "dynamic_mid_ranges.csv"));
    if (mode == "track") simulate.insert(simulate.end(), {"--epochs", "0:300"});
    const CommandResult sim = run_dcoupling(simulate);
    ASSERT_EQ(sim.exit_code, 0) << sim.err;
    EXPECT_EQ(sim.out.substr(0, sim.out.find('\n')), "t,epoch,anchor_a,anchor_b,tag_id,tdoa,gt_x,gt_y,gt_z");
    EXPECT_NE(sim.err.find("NLOS outliers"), std::string::npos) << sim.err;
    write_file(dir / "tdoa.csv", sim.out);
    std::vector<std::string> args{"locate",
                                  "--anchors",
                                  data("anchors.csv"),
                                  "--ranges",
                                  (dir / "tdoa.csv").string(),
                                  "--tdoa",
                                  "--height",
                                  "0.964",
                                  "--range-sigma",
                                  "0.0707",
                                  "--summary",
                                  (dir / "s.json").string()};
    if (mode == "track") args.push_back("--track");
    const CommandResult r = run_dcoupling(args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto s = nlohmann::json::parse(read_file(dir / "s.json"));
    EXPECT_EQ(s["fixes"]["located"], s["fixes"]["total"]);
    // 8 anchors, 0.05 m per arrival: about 0.08 m per single fix, 0.05 m tracked; outliers rejected.
    EXPECT_LT(s["error"]["rmse"].get<double>(), mode == "single" ? 0.12 : 0.07) << r.err;
    EXPECT_GT(s["rejected_ranges"].get<int>(), 0);
  }
}

TEST(TdoaCli, BadTdoaInputIsLocatedAndLeavesNoOutput) {
  const TempDir dir("tdoa_bad");
  write_file(dir / "anchors.csv", kAnchors);
  const std::string header = "t,epoch,anchor_a,anchor_b,tag_id,tdoa\n";
  const std::string good = "0,0,A,B,t,0.5\n";
  struct Case {
    std::string name, file, expected;
  };
  const std::vector<Case> cases = {
      {"unknown anchor_b", header + good + "0,0,B,Z,t,0.1\n",
       "tdoa.csv:3:7: anchor_b: expected one of the anchors"},
      {"same anchor", header + "0,0,C,C,t,0.1\n",
       "tdoa.csv:2:7: anchor_b: expected an anchor other than anchor_a"},
      {"bad tdoa", header + "0,0,A,C,t,nan\n", "tdoa.csv:2:11: tdoa: expected a finite number"},
      {"pair twice", header + good + "0,0,B,A,t,-0.5\n",
       "tdoa.csv:3:7: anchor_b: expected each anchor pair once per epoch and tag, got anchors 'B', 'A' again "
       "for "
       "tag 't' in epoch 0 (first on line 2)"},
      {"ranges header", "t,epoch,anchor_id,tag_id,range\n0,0,A,t,1\n",
       "header: expected a column 'anchor_a'"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    write_file(dir / "tdoa.csv", c.file);
    const CommandResult r = run_dcoupling({"locate", "--anchors", (dir / "anchors.csv").string(), "--ranges",
                                           (dir / "tdoa.csv").string(), "--tdoa"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << r.err;
  }
  write_file(dir / "tdoa.csv", header + good);
  write_file(dir / "bias.csv", "anchor_id,tag_id,bias\nA,t,0.1\n");
  const CommandResult bias =
      run_dcoupling({"locate", "--anchors", (dir / "anchors.csv").string(), "--ranges",
                     (dir / "tdoa.csv").string(), "--tdoa", "--bias", (dir / "bias.csv").string()});
  EXPECT_EQ(bias.exit_code, 2);
  EXPECT_NE(bias.err.find("--bias: expected ranges"), std::string::npos) << bias.err;
  EXPECT_TRUE(bias.out.empty());
  // The simulation needs ground truth; nothing is written when it has none.
  write_file(dir / "ranges.csv", "t,epoch,anchor_id,tag_id,range\n0,0,A,t,1\n");
  const CommandResult sim = run_dcoupling({"locate", "--anchors", (dir / "anchors.csv").string(), "--ranges",
                                           (dir / "ranges.csv").string(), "--simulate", "tdoa"});
  EXPECT_EQ(sim.exit_code, 2);
  EXPECT_NE(sim.err.find("ranges.csv:1: header: expected ground-truth columns"), std::string::npos)
      << sim.err;
  EXPECT_TRUE(sim.out.empty());
  const CommandResult both = run_dcoupling({"locate", "--anchors", (dir / "anchors.csv").string(), "--ranges",
                                            (dir / "ranges.csv").string(), "--simulate", "tdoa", "--track"});
  EXPECT_EQ(both.exit_code, 2);
  EXPECT_NE(
      both.err.find("--simulate: expected no localization option (it writes measurements, not positions), "
                    "got --track"),
      std::string::npos)
      << both.err;
  EXPECT_TRUE(both.out.empty());
}
