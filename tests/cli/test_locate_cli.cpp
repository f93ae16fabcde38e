// `dcoupling locate` / `dcoupling calibrate` through the real binary: exact recovery on
// synthetic ranges, the accuracy targets on the committed UWB data, the coplanar refusal,
// every malformed-input case (message and exit code 2), --skip-bad, and streaming in a pipe.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_harness.hpp"
#include "dcoupling/core/random.hpp"
#include "dcoupling/io/number_format.hpp"

using namespace dcoupling::testing;
using dcoupling::Rng;
using dcoupling::io::format_number;
namespace fs = std::filesystem;

namespace {

/// `dcoupling ARGS < stdin_file` through the shared harness.
CommandResult run_cli(const std::vector<std::string>& args, const fs::path& stdin_file = {}) {
  return run_dcoupling(args, stdin_file.empty() ? std::string() : read_file(stdin_file));
}

/// `bash SCRIPT ARG` with its output captured (for the data conversion script).
CommandResult run_bash_script(const fs::path& script, const std::string& arg) {
  const TempDir io("script");
  const std::string command = "bash '" + script.string() + "' '" + arg + "' >'" + (io / "out").string() +
                              "' 2>'" + (io / "err").string() + "'";
  const int status = std::system(command.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, read_file(io / "out"), read_file(io / "err")};
}

/// Rows of a CSV text split at commas (header included).
std::vector<std::vector<std::string>> parse_csv(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    std::vector<std::string> fields;
    std::size_t start = 0;
    for (;;) {
      const std::size_t comma = line.find(',', start);
      fields.push_back(line.substr(start, comma - start));
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    rows.push_back(std::move(fields));
  }
  return rows;
}

const std::string kData = "data/uwb-planar/";

std::string data(const std::string& name) { return (source_dir() / (kData + name)).string(); }

nlohmann::json read_json(const fs::path& path) { return nlohmann::json::parse(read_file(path)); }

/// A synthetic recording: anchors, tags moving at random, exact ranges, some anchors
/// missing per (epoch, tag), ground truth.
struct Synthetic {
  Eigen::MatrixXd anchors;  // 3 x p
  std::string anchors_csv, ranges_csv;
  std::vector<Eigen::Vector3d> truth;  // per (epoch, tag) in output order
};

Synthetic make_synthetic(std::uint64_t seed, bool planar_height, double height = 0.0) {
  Rng rng(seed);
  Synthetic s;
  const int p = 7;
  s.anchors.resize(3, p);
  for (int a = 0; a < p; ++a) {
    s.anchors(0, a) = rng.uniform(-6, 6);
    s.anchors(1, a) = rng.uniform(-6, 6);
    s.anchors(2, a) = planar_height ? 2.5 + rng.uniform(-0.01, 0.01) : rng.uniform(-3, 3);
  }
  s.anchors_csv = "anchor_id,x,y,z\n";
  for (int a = 0; a < p; ++a)
    s.anchors_csv += "anc" + std::to_string(a) + "," + format_number(s.anchors(0, a)) + "," +
                     format_number(s.anchors(1, a)) + "," + format_number(s.anchors(2, a)) + "\n";
  s.ranges_csv = "t,epoch,anchor_id,tag_id,range,gt_x,gt_y,gt_z\n";
  for (int epoch = 0; epoch < 40; ++epoch) {
    const double t = 0.1 * epoch;
    for (const char* tag : {"left", "right", "9"}) {
      const Eigen::Vector3d x(rng.uniform(-4, 4), rng.uniform(-4, 4),
                              planar_height ? height : rng.uniform(-2, 2));
      s.truth.push_back(x);
      const int missing = static_cast<int>(rng.uniform(0, p + 3));  // >= p: none missing
      for (int a = 0; a < p; ++a) {
        if (a == missing) continue;
        s.ranges_csv += format_number(t) + "," + std::to_string(epoch) + ",anc" + std::to_string(a) + "," +
                        tag + "," + format_number((s.anchors.col(a) - x).norm()) + "," + format_number(x[0]) +
                        "," + format_number(x[1]) + "," + format_number(x[2]) + "\n";
      }
    }
  }
  return s;
}

/// Max distance between the output positions and the truth.
double max_position_error(const std::string& out, const std::vector<Eigen::Vector3d>& truth, int dimension,
                          int first_coordinate_column = 3) {
  const auto rows = parse_csv(out);
  EXPECT_EQ(rows.size(), truth.size() + 1);
  double worst = 0;
  for (std::size_t k = 1; k < rows.size() && k - 1 < truth.size(); ++k) {
    double squared = 0;
    for (int c = 0; c < dimension; ++c)
      squared += std::pow(
          std::stod(rows[k][static_cast<std::size_t>(first_coordinate_column + c)]) - truth[k - 1][c], 2);
    worst = std::max(worst, std::sqrt(squared));
  }
  return worst;
}

}  // namespace

// calibrate's option rules are CalibrateRequest::validate()'s, the field spelled as the flag
// (Python's calibrate() gets the same rules under its keywords: tests/python/test_locate.py).
TEST(LocateCli, CalibrateOptionRulesNameTheFlag) {
  TempDir dir("calibrate-rules");
  write_file(dir / "planar.csv", "anchor_id,x,y\na,0,0\nb,5,0\nc,0,5\n");
  const std::string anchors = data("anchors.csv"), ranges = data("dynamic_mid_ranges.csv");
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--anchors", anchors, "--dimension", "4"}, "--dimension: expected 2 or 3, got 4"},
      {{"--anchors", anchors, "--height", "1", "--pattern-min-speed", "-1"},
       "--pattern-min-speed: expected a finite number >= 0 (m/s), got -1"},
      {{"--anchors", anchors, "--height", "1e300"}, "--height: expected a finite height within +-1e6"},
      {{"--anchors", (dir / "planar.csv").string(), "--height", "1"},
       "--height: expected anchors with a z column (the height is the tag's z), got 2-D anchors"}};
  for (const auto& [options, message] : cases) {
    std::vector<std::string> args{"calibrate", "--ranges", ranges};
    args.insert(args.end(), options.begin(), options.end());
    const CommandResult r = run_cli(args);
    EXPECT_EQ(r.exit_code, 2) << message;
    EXPECT_NE(r.err.find("error: " + message), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out.substr(0, 200);
  }
}

TEST(LocateCli, SyntheticExactRanges3DRecoverPositionsTo1e9) {
  const TempDir temp("locate");
  const fs::path& dir = temp.path();
  const Synthetic s = make_synthetic(41, false);
  write_file(dir / "anchors.csv", s.anchors_csv);
  write_file(dir / "ranges.csv", s.ranges_csv);
  const CommandResult r =
      run_cli({"locate", "--anchors", (dir / "anchors.csv").string(), "--ranges",
               (dir / "ranges.csv").string(), "--summary", (dir / "summary.json").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(
      r.out.substr(0, r.out.find('\n')),
      "t,epoch,tag_id,x,y,z,cov_xx,cov_xy,cov_xz,cov_yy,cov_yz,cov_zz,rejected,robust,rejected_anchors,err");
  EXPECT_LT(max_position_error(r.out, s.truth, 3), 1e-9);
  const nlohmann::json summary = read_json(dir / "summary.json");
  EXPECT_EQ(summary["fixes"]["located"], 120);
  EXPECT_EQ(summary["fixes"]["skipped"], 0);
  EXPECT_LT(summary["error"]["max"].get<double>(), 1e-9);
  // Tag ids come back as written, epochs in order.
  const auto rows = parse_csv(r.out);
  EXPECT_EQ(rows[1][1], "0");
  EXPECT_EQ(rows[1][2], "left");
  EXPECT_EQ(rows[3][2], "9");
  EXPECT_EQ(rows.back()[1], "39");
}

TEST(LocateCli, SyntheticExactRangesPlanarWithHeightRecoverTo1e9BothLinearAndRefined) {
  const TempDir temp("locate");
  const fs::path& dir = temp.path();
  const Synthetic s = make_synthetic(43, true, 0.8);
  write_file(dir / "anchors.csv", s.anchors_csv);
  write_file(dir / "ranges.csv", s.ranges_csv);
  const CommandResult r = run_cli({"locate", "--anchors", (dir / "anchors.csv").string(), "--ranges",
                                   (dir / "ranges.csv").string(), "--height", "0.8", "--refine"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.substr(0, r.out.find('\n')),
            "t,epoch,tag_id,x,y,x_linear,y_linear,cov_xx,cov_xy,cov_yy,rejected,robust,rejected_anchors,err,"
            "err_linear");
  EXPECT_LT(max_position_error(r.out, s.truth, 2, 3), 1e-9);
  EXPECT_LT(max_position_error(r.out, s.truth, 2, 5), 1e-9);
  // The same anchors without --height are (nearly) coplanar: a free solve is refused.
  const CommandResult refused = run_cli(
      {"locate", "--anchors", (dir / "anchors.csv").string(), "--ranges", (dir / "ranges.csv").string()});
  EXPECT_EQ(refused.exit_code, 2);
}

TEST(LocateCli, StandardInputGivesTheSameOutputAsAFile) {
  const TempDir temp("locate");
  const fs::path& dir = temp.path();
  const Synthetic s = make_synthetic(47, false);
  write_file(dir / "anchors.csv", s.anchors_csv);
  write_file(dir / "ranges.csv", s.ranges_csv);
  const CommandResult from_file = run_cli(
      {"locate", "--anchors", (dir / "anchors.csv").string(), "--ranges", (dir / "ranges.csv").string()});
  const CommandResult from_stdin =
      run_cli({"locate", "--anchors", (dir / "anchors.csv").string()}, dir / "ranges.csv");
  const CommandResult dash =
      run_cli({"locate", "--anchors", (dir / "anchors.csv").string(), "--ranges", "-"}, dir / "ranges.csv");
  ASSERT_EQ(from_file.exit_code, 0) << from_file.err;
  ASSERT_EQ(from_stdin.exit_code, 0) << from_stdin.err;
  EXPECT_EQ(from_stdin.out, from_file.out);
  EXPECT_EQ(dash.out, from_file.out);
  EXPECT_NE(from_stdin.err.find("<stdin>"), std::string::npos) << from_stdin.err;
}

TEST(LocateCli, StreamsEachEpochAsSoonAsItIsCompleteInAPipe) {
  const TempDir temp("locate");
  const fs::path& dir = temp.path();
  const Synthetic s = make_synthetic(53, false);
  write_file(dir / "anchors.csv", s.anchors_csv);
  // Split the input after the first row of epoch 1.
  const std::size_t epoch1 = s.ranges_csv.find("\n0.1,1,") + 1;
  const std::size_t split = s.ranges_csv.find('\n', epoch1) + 1;
  int to_child[2], from_child[2];
  ASSERT_EQ(pipe(to_child), 0);
  ASSERT_EQ(pipe(from_child), 0);
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(to_child[0], 0);
    dup2(from_child[1], 1);
    close(to_child[1]);
    close(from_child[0]);
    const int devnull = open("/dev/null", O_WRONLY);
    dup2(devnull, 2);
    const std::string anchors = (dir / "anchors.csv").string();
    execl(test_program(), test_program(), "locate", "--anchors", anchors.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  close(to_child[0]);
  close(from_child[1]);
  ASSERT_EQ(write(to_child[1], s.ranges_csv.data(), split), static_cast<ssize_t>(split));
  // With the input still open, epoch 0 (three tags) must arrive: header + 3 rows.
  std::string received;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::count(received.begin(), received.end(), '\n') < 4 &&
         std::chrono::steady_clock::now() < deadline) {
    pollfd p{from_child[0], POLLIN, 0};
    if (poll(&p, 1, 100) > 0) {
      char buffer[4096];
      const ssize_t n = read(from_child[0], buffer, sizeof buffer);
      if (n <= 0) break;
      received.append(buffer, static_cast<std::size_t>(n));
    }
  }
  EXPECT_EQ(std::count(received.begin(), received.end(), '\n'), 4) << received;
  EXPECT_EQ(received.find(",1,"), std::string::npos) << "epoch 1 was written before it was complete:\n"
                                                     << received;
  // The rest, then end of input: every epoch arrives.
  const std::string rest = s.ranges_csv.substr(split);
  ASSERT_EQ(write(to_child[1], rest.data(), rest.size()), static_cast<ssize_t>(rest.size()));
  close(to_child[1]);
  for (;;) {
    char buffer[4096];
    const ssize_t n = read(from_child[0], buffer, sizeof buffer);
    if (n <= 0) break;
    received.append(buffer, static_cast<std::size_t>(n));
  }
  close(from_child[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_LT(max_position_error(received, s.truth, 3), 1e-9);
}

TEST(LocateCli, MidRecordingRawRangesPlanarRmseAbout15cm) {
  const TempDir temp("locate");
  const fs::path& dir = temp.path();
  const CommandResult r =
      run_cli({"locate", "--anchors", data("anchors.csv"), "--ranges", data("dynamic_mid_ranges.csv"),
               "--height", "0.964", "--summary", (dir / "s.json").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json s = read_json(dir / "s.json");
  EXPECT_EQ(s["fixes"]["total"], 3873);  // 1291 epochs x 3 tags
  EXPECT_EQ(s["fixes"]["skipped"], 0);
  const double rmse = s["error"]["rmse"];
  EXPECT_GT(rmse, 0.13);  // raw ranges read long: not suspiciously good either
  EXPECT_LT(rmse, 0.16);
  // 0.1499 with the robust test (default), 0.1485 without it (docs/localization.md).
  EXPECT_NE(r.err.find("rmse 0.1499"), std::string::npos) << r.err;  // the summary is on stderr too
  EXPECT_EQ(parse_csv(r.out).size(), 3874u);
}

TEST(LocateCli, BiasFromFirstHalfBringsSecondHalfAndStaticRunsBelow10cm) {
  const TempDir temp("locate");
  const fs::path& dir = temp.path();
  const fs::path bias = dir / "bias.csv";
  const CommandResult cal = run_cli({"calibrate", "--anchors", data("anchors.csv"), "--ranges",
                                     data("dynamic_mid_ranges.csv"), "--epochs", "0:645"});
  ASSERT_EQ(cal.exit_code, 0) << cal.err;
  write_file(bias, cal.out);
  const auto rows = parse_csv(cal.out);
  ASSERT_EQ(rows.size(), 25u);  // header + 8 anchors x 3 tags
  EXPECT_EQ(rows[0], (std::vector<std::string>{"anchor_id", "tag_id", "bias", "n", "mad"}));
  for (std::size_t k = 1; k < rows.size(); ++k) {
    EXPECT_EQ(rows[k][3], "645");  // one range per pair per epoch of the first half
    const double b = std::stod(rows[k][2]);
    EXPECT_GT(b, 0.05);  // the data's README: +0.08 to +0.31 m
    EXPECT_LT(b, 0.35);
  }
  const auto rmse_of = [&](const std::vector<std::string>& extra, const std::string& name) {
    std::vector<std::string> args{"locate", "--anchors", data("anchors.csv"),  "--height",
                                  "0.964",  "--summary", (dir / name).string()};
    args.insert(args.end(), extra.begin(), extra.end());
    const CommandResult r = run_cli(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json s = read_json(dir / name);
    EXPECT_EQ(s["fixes"]["skipped"], 0) << name;
    return std::make_pair(s["error"]["rmse"].get<double>(), s["error"]["count"].get<int>());
  };
  const auto second_half =
      rmse_of({"--ranges", data("dynamic_mid_ranges.csv"), "--epochs", "645:", "--bias", bias.string()},
              "second.json");
  EXPECT_EQ(second_half.second, 646 * 3);
  EXPECT_LT(second_half.first, 0.10);
  const auto statics =
      rmse_of({"--ranges", data("static_0814_ranges.csv"), "--bias", bias.string()}, "static.json");
  EXPECT_EQ(statics.second, 90);  // 30 runs x 3 tags
  EXPECT_LT(statics.first, 0.10);
  const auto statics_raw = rmse_of({"--ranges", data("static_0814_ranges.csv")}, "static_raw.json");
  EXPECT_GT(statics_raw.first, 0.13);  // the calibration is what gets below 10 cm
  // Refinement with equal weights on the calibrated half: reported next to the linear one, not worse.
  write_file(dir / "w.csv",
             "anchor_id,sigma\n0,0.05\n1,0.05\n2,0.05\n3,0.05\n4,0.05\n5,0.05\n6,0.05\n7,0.05\n");
  const CommandResult refined =
      run_cli({"locate", "--anchors", data("anchors.csv"), "--height", "0.964", "--ranges",
               data("dynamic_mid_ranges.csv"), "--epochs", "645:", "--bias", bias.string(), "--refine",
               "--weights", (dir / "w.csv").string(), "--summary", (dir / "refined.json").string()});
  ASSERT_EQ(refined.exit_code, 0) << refined.err;
  const nlohmann::json rs = read_json(dir / "refined.json");
  EXPECT_NEAR(rs["error_linear"]["rmse"].get<double>(), second_half.first, 1e-12);
  EXPECT_LT(rs["error"]["rmse"].get<double>(), rs["error_linear"]["rmse"].get<double>());
}

// Anchors the estimator refuses (two at one place): its own fault, with the anchors named by the
// file's ids (the core names them by index).
TEST(LocateCli, RepeatedAnchorsAreNamedByTheirIds) {
  const TempDir dir("repeated_anchors");
  write_file(dir / "a.csv", "anchor_id,x,y,z\na,0,0,0\nb,4,0,0.5\nc,0,4,2.5\nd,4,4,1\ne,4,0,0.5\n");
  write_file(dir / "r.csv", "t,epoch,anchor_id,tag_id,range\n0,0,a,t,1\n0,0,b,t,1\n0,0,c,t,1\n0,0,d,t,1\n");
  const CommandResult r = run_cli({"locate", "--anchors", (dir / "a.csv").string(), "--ranges",
                                   (dir / "r.csv").string(), "--dimension", "3"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(
      r.err.find("a.csv: anchors 'b' and 'e': expected distinct anchors, got [4, 0, 0.5] and [4, 0, 0.5]"),
      std::string::npos)
      << r.err;
}

TEST(LocateCli, FreeThreeDSolveOnCoplanarAnchorsIsRefusedWithTheExplanation) {
  const CommandResult r =
      run_cli({"locate", "--anchors", data("anchors.csv"), "--ranges", data("dynamic_mid_ranges.csv")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.out.empty()) << r.out.substr(0, 200);
  EXPECT_NE(r.err.find("error: " + data("anchors.csv") + ": anchors: expected anchors that span 3-D"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("8 anchors nearly coplanar"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("plane normal [0, 0, 1] is not observable"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--height Z"), std::string::npos) << r.err;
  // --dimension 3 is the same request.
  EXPECT_EQ(run_cli({"locate", "--anchors", data("anchors.csv"), "--dimension", "3", "--ranges",
                     data("dynamic_mid_ranges.csv")})
                .exit_code,
            2);
}

TEST(LocateCli, StaticRangesFileIsWhatTheConversionScriptMakes) {
  const CommandResult r =
      run_bash_script(source_dir() / "scripts/uwb-static-to-ranges.sh", data("static_0814_summary.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, read_file(data("static_0814_ranges.csv")));
}

namespace {

struct BadInputCase {
  const char* name;
  std::string ranges;   // written as ranges.csv (header included)
  std::string message;  // after "error: DIR/ranges.csv"
  const char* reason;   // --skip-bad count key; nullptr: not skippable
};

const std::string kHeader = "t,epoch,anchor_id,tag_id,range\n";
const std::string kGood = "0,0,0,0,1.0\n0,0,1,0,2.0\n0,0,2,0,2.0\n";

std::vector<BadInputCase> bad_input_cases() {
  return {
      {"non_numeric_range", kHeader + kGood + "0,0,3,0,far\n",
       ":5:9: range: expected a number (metres), got 'far'", "bad_range"},
      {"negative_range", kHeader + kGood + "0,0,3,0,-1.5\n", ":5:9: range: expected a range >= 0, got '-1.5'",
       "bad_range"},
      {"non_finite_range", kHeader + kGood + "0,0,3,0,nan\n",
       ":5:9: range: expected a finite number, got 'nan'", "bad_range"},
      {"unknown_anchor", kHeader + kGood + "0,0,12,0,2.5\n",
       ":5:5: anchor_id: expected one of the anchors in ANCHORS (0, 1, 2, 3), got '12'", "unknown_anchor"},
      {"malformed_line", kHeader + kGood + "0,0;3;0;2.5\n",
       ":5: expected 5 comma-separated fields (as in the header), got 2 in '0,0;3;0;2.5'", "malformed_line"},
      {"duplicate_anchor", kHeader + kGood + "0,0,1,0,2.2\n",
       ":5:5: anchor_id: expected each anchor once per epoch and tag, got anchor '1' again for tag '0' in "
       "epoch 0 "
       "(first on line 3)",
       "duplicate_anchor"},
      {"epoch_out_of_order", kHeader + "1,1,0,0,1.0\n1,1,1,0,2.0\n1,1,2,0,2.0\n0,0,3,0,1\n",
       ":5:3: epoch: expected epochs in increasing order, the rows of each epoch together, got epoch 0 after "
       "epoch 1",
       "out_of_order"},
      {"missing_column", "t,epoch,anchor_id,tag_id,distance\n" + kGood,
       ":1: header: expected a column 'range', got columns t,epoch,anchor_id,tag_id,distance", nullptr},
      {"empty_file", "", ": header: expected a header line with columns t,anchor_id,range", nullptr},
  };
}

}  // namespace

TEST(LocateCli, EachMalformedInputGivesItsLocatedMessageAndExitCode2) {
  const TempDir temp("locate");
  const fs::path& dir = temp.path();
  const std::string anchors = (dir / "anchors.csv").string();
  write_file(anchors, "anchor_id,x,y\n0,0,0\n1,4,0\n2,0,3\n3,4,3\n");
  for (const BadInputCase& c : bad_input_cases()) {
    const std::string ranges = (dir / (std::string(c.name) + ".csv")).string();
    write_file(ranges, c.ranges);
    std::string expected = "error: " + ranges + c.message;
    if (const auto at = expected.find("ANCHORS"); at != std::string::npos) expected.replace(at, 7, anchors);
    const CommandResult r = run_cli({"locate", "--anchors", anchors, "--ranges", ranges});
    EXPECT_EQ(r.exit_code, 2) << c.name << "\n" << r.err;
    EXPECT_NE(r.err.find(expected), std::string::npos)
        << c.name << "\nexpected: " << expected << "\ngot: " << r.err;
    // calibrate reads the same format and says the same.
    const CommandResult cal = run_cli({"calibrate", "--anchors", anchors, "--ranges", ranges});
    EXPECT_EQ(cal.exit_code, 2) << c.name << "\n" << cal.err;
    const std::string json = (dir / (std::string(c.name) + ".json")).string();
    const CommandResult skipped =
        run_cli({"locate", "--anchors", anchors, "--ranges", ranges, "--skip-bad", "--summary", json});
    if (!c.reason) {
      EXPECT_EQ(skipped.exit_code, 2) << c.name << ": header problems are never skipped";
      continue;
    }
    EXPECT_EQ(skipped.exit_code, 0) << c.name << "\n" << skipped.err;
    EXPECT_NE(skipped.err.find("warning: " + expected.substr(7) + " (row skipped)"), std::string::npos)
        << c.name << "\n"
        << skipped.err;
    const nlohmann::json s = read_json(json);
    EXPECT_EQ(s["rows"]["bad_skipped"], 1) << c.name;
    EXPECT_EQ(s["rows"]["bad_by_reason"][c.reason], 1) << c.name;
    EXPECT_EQ(s["fixes"]["located"], 1) << c.name << ": the good rows still give their epoch";
  }
}

TEST(LocateCli, BadSideFilesAndOptionsAreExitCode2WithTheirMessage) {
  const TempDir temp("locate");
  const fs::path& dir = temp.path();
  const std::string anchors = (dir / "anchors.csv").string(), ranges = (dir / "ranges.csv").string();
  write_file(anchors, "anchor_id,x,y\n0,0,0\n1,4,0\n2,0,3\n");
  write_file(ranges, kHeader + kGood);
  const auto expect_error = [&](const std::vector<std::string>& args, const std::string& message) {
    const CommandResult r = run_cli(args);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << "expected: " << message << "\ngot: " << r.err;
  };
  write_file(dir / "bad_anchors.csv", "anchor_id,x,y\n0,0,0\n1,four,0\n");
  expect_error({"locate", "--anchors", (dir / "bad_anchors.csv").string(), "--ranges", ranges},
               (dir / "bad_anchors.csv").string() + ":3:3: x: expected a number (metres), got 'four'");
  expect_error({"locate", "--anchors", (dir / "missing.csv").string(), "--ranges", ranges},
               (dir / "missing.csv").string() + ": cannot open: No such file or directory");
  expect_error({"locate", "--anchors", anchors, "--ranges", (dir / "missing.csv").string()}, "cannot open");
  expect_error({"locate", "--anchors", anchors, "--ranges", dir.string()},
               dir.string() + ": expected a file, got a directory");
  write_file(dir / "bias.csv", "anchor_id,tag_id,bias\n0,0,0.1\n7,0,0.1\n");
  expect_error({"locate", "--anchors", anchors, "--ranges", ranges, "--bias", (dir / "bias.csv").string()},
               (dir / "bias.csv").string() + ":3:1: anchor_id: expected one of the anchors");
  write_file(dir / "w.csv", "anchor_id,sigma\n0,0.1\n1,-2\n2,0.1\n");
  expect_error(
      {"locate", "--anchors", anchors, "--ranges", ranges, "--refine", "--weights", (dir / "w.csv").string()},
      (dir / "w.csv").string() + ":3:3: sigma: expected a standard deviation > 0, got '-2'");
  write_file(dir / "w.csv", "anchor_id,sigma\n0,0.1\n1,0.2\n2,0.1\n");
  expect_error({"locate", "--anchors", anchors, "--ranges", ranges, "--weights", (dir / "w.csv").string()},
               "error: --weights: expected only with --refine");
  expect_error({"locate", "--anchors", anchors, "--ranges", ranges, "--epochs", "10"},
               "epochs: expected FROM:TO (either side may be empty, TO excluded), got '10'");
  expect_error({"locate", "--anchors", anchors, "--ranges", ranges, "--height", "1"},
               "tag height: expected 3-D anchors");
  expect_error({"calibrate", "--anchors", anchors, "--ranges", ranges},
               "header: expected ground-truth columns gt_x,gt_y[,gt_z]");
  // Distinct in space, the same point once z is dropped: named by id, with both coordinates.
  const std::string stacked = (dir / "stacked.csv").string();
  write_file(stacked, "anchor_id,x,y,z\nA,0,0,0\nB,5,0,0\nC,0,5,0\nD,0,0,3\n");
  expect_error(
      {"locate", "--anchors", stacked, "--ranges", ranges, "--height", "1"},
      stacked +
          ": anchors 'A' (0, 0, 0) and 'D' (0, 0, 3): expected anchors distinct in the x-y plane "
          "(--height solves x, y from horizontal ranges), got the same projection (0, 0), closer than "
          "the tolerance 7.07107e-09 (1e-09 x the projected anchors' extent)");
  expect_error({"locate", "--anchors", stacked, "--ranges", ranges, "--dimension", "2"},
               "(--dimension 2 drops z), got the same projection (0, 0)");
}

TEST(LocateCli, EpochsThatCannotBeSolvedAreWarnedAndCounted) {
  const TempDir temp("locate");
  const fs::path& dir = temp.path();
  const std::string anchors = (dir / "anchors.csv").string(), ranges = (dir / "ranges.csv").string();
  write_file(anchors, "anchor_id,x,y\n0,0,0\n1,4,0\n2,8,0\n3,0,3\n");
  // Epoch 0: two anchors. Epoch 1: three collinear anchors. Epoch 2: fine.
  write_file(
      ranges,
      kHeader + "0,0,0,0,1\n0,0,1,0,3\n1,1,0,0,1\n1,1,1,0,3\n1,1,2,0,7\n2,2,0,0,1\n2,2,1,0,3\n2,2,3,0,2\n");
  const CommandResult r =
      run_cli({"locate", "--anchors", anchors, "--ranges", ranges, "--summary", (dir / "s.json").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(
      r.err.find(ranges + ":2: epoch 0, tag '0' skipped: 2 anchor(s) reported, a 2-D solve needs at least 3"),
      std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find(ranges + ":4: epoch 1, tag '0' skipped: anchors [0, 1, 2]: 3 anchors collinear"),
            std::string::npos)
      << r.err;
  const nlohmann::json s = read_json(dir / "s.json");
  EXPECT_EQ(s["fixes"]["total"], 3);
  EXPECT_EQ(s["fixes"]["located"], 1);
  EXPECT_EQ(s["fixes"]["skipped_by_reason"]["too_few_anchors"], 1);
  EXPECT_EQ(s["fixes"]["skipped_by_reason"]["degenerate_anchors"], 1);
  EXPECT_EQ(parse_csv(r.out).size(), 2u);
}
