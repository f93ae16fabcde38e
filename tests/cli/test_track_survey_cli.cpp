// `dcoupling locate --track/--smooth`, the robust single-epoch fix, NLOS injection and
// `dcoupling survey` through the real binary, on the committed UWB recording: the accuracy
// and covariance numbers docs/localization.md reports (with margins), byte-identical reruns,
// and bad input (exit 2, the anchor named).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_harness.hpp"

using namespace dcoupling::testing;
namespace fs = std::filesystem;

namespace {

std::string data(const std::string& name) { return (source_dir() / ("data/uwb-planar/" + name)).string(); }

nlohmann::json read_json(const fs::path& path) { return nlohmann::json::parse(read_file(path)); }

std::string header_of(const std::string& csv) { return csv.substr(0, csv.find('\n')); }

/// Bias from the first half of the mid recording (the documented protocol).
fs::path first_half_bias(const TempDir& dir) {
  const CommandResult c =
      run_dcoupling({"calibrate", "--anchors", data("anchors.csv"), "--ranges",
                     data("dynamic_mid_ranges.csv"), "--height", "0.964", "--epochs", "0:645"});
  EXPECT_EQ(c.exit_code, 0) << c.err;
  write_file(dir / "bias.csv", c.out);
  return dir / "bias.csv";
}

nlohmann::json locate_second_half(const TempDir& dir, const fs::path& bias, std::vector<std::string> extra,
                                  std::string* out = nullptr) {
  std::vector<std::string> args = {"locate",
                                   "--anchors",
                                   data("anchors.csv"),
                                   "--ranges",
                                   data("dynamic_mid_ranges.csv"),
                                   "--height",
                                   "0.964",
                                   "--epochs",
                                   "645:",
                                   "--bias",
                                   bias.string(),
                                   "--summary",
                                   (dir / "s.json").string()};
  args.insert(args.end(), extra.begin(), extra.end());
  const CommandResult r = run_dcoupling(args);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  if (out) *out = r.out;
  return read_json(dir / "s.json");
}

}  // namespace

TEST(TrackCli, TrackedFixesBeatSingleEpochWithAnHonestCovariance) {
  const TempDir dir("track");
  const fs::path bias = first_half_bias(dir);
  std::string out;
  const nlohmann::json single = locate_second_half(dir, bias, {});
  const nlohmann::json track = locate_second_half(dir, bias, {"--track"}, &out);
  EXPECT_EQ(header_of(out), "t,epoch,tag_id,x,y,vx,vy,cov_xx,cov_xy,cov_yy,rejected,err");
  EXPECT_EQ(track["mode"], "track");
  EXPECT_EQ(track["fixes"]["located"], 1938);
  const double rmse = track["error"]["rmse"], single_rmse = single["error"]["rmse"];
  EXPECT_LT(rmse, 0.070);  // measured 0.0665 (docs/localization.md)
  EXPECT_LT(rmse, single_rmse);
  EXPECT_LT(track["error"]["max"].get<double>(), 0.20);
  const double nees = track["nees"]["inside_95"];
  EXPECT_GT(nees, 0.80);
  EXPECT_LT(nees, 0.995);
  std::string smoothed_rows, rts_rows;
  const nlohmann::json smooth = locate_second_half(dir, bias, {"--smooth"}, &smoothed_rows);
  EXPECT_EQ(smooth["mode"], "smooth");
  EXPECT_EQ(smooth["smooth_covariance"], "filtered");
  EXPECT_EQ(smooth["smoothed_covariance"], "filtered");  // the older spelling, for one release
  EXPECT_LT(smooth["error"]["rmse"].get<double>(), rmse);
  // The default keeps the filter's covariance: honest on these ranges (measured 0.977) ...
  const double smoothed_nees = smooth["nees"]["inside_95"];
  EXPECT_GT(smoothed_nees, 0.80);
  EXPECT_LT(smoothed_nees, 0.995);
  // ... where the smoother's own, right for white errors, is overconfident (measured 0.676).
  const nlohmann::json rts =
      locate_second_half(dir, bias, {"--smooth", "--smooth-covariance", "rts"}, &rts_rows);
  EXPECT_EQ(rts["smooth_covariance"], "rts");
  EXPECT_EQ(rts["smoothed_covariance"], "rts");
  EXPECT_LT(rts["nees"]["inside_95"].get<double>(), 0.80);
  EXPECT_EQ(rts["error"]["rmse"], smooth["error"]["rmse"]) << "the covariance choice moves no position";
  EXPECT_NE(smoothed_rows, rts_rows);
}

TEST(TrackCli, NlosInjectionIsSeededAndTheRobustFixAndGateSurviveIt) {
  const TempDir dir("nlos");
  const fs::path bias = first_half_bias(dir);
  std::string a, b;
  const nlohmann::json robust =
      locate_second_half(dir, bias, {"--inject-nlos", "0.05", "--nlos-seed", "3"}, &a);
  locate_second_half(dir, bias, {"--inject-nlos", "0.05", "--nlos-seed", "3"}, &b);
  EXPECT_EQ(a, b) << "same seed, same bytes";
  const std::uint64_t injected = robust["nlos_injection"]["injected"];
  EXPECT_NEAR(static_cast<double>(injected), 0.05 * 15504, 4 * std::sqrt(0.05 * 15504));
  EXPECT_LT(robust["error"]["p95"].get<double>(), 0.15);
  EXPECT_GT(robust["rejected_ranges"].get<std::uint64_t>(), injected * 8 / 10);
  const nlohmann::json plain =
      locate_second_half(dir, bias, {"--inject-nlos", "0.05", "--nlos-seed", "3", "--robust", "off"});
  EXPECT_GT(plain["error"]["p95"].get<double>(), 0.5) << "without the test the outliers stay";
  EXPECT_EQ(plain["rejected_ranges"], 0);
  const nlohmann::json track =
      locate_second_half(dir, bias, {"--track", "--inject-nlos", "0.05", "--nlos-seed", "3"});
  EXPECT_LT(track["error"]["rmse"].get<double>(), 0.075);
}

// calibrate --pattern heading, then --track: the numbers docs/localization.md reports for the
// bearing pattern, second harmonic (measured 0.0634 m on the second half, 0.0604 m on the
// held-out third, against 0.0665 and 0.0646 with the constants alone).
TEST(TrackCli, BearingPatternFromCalibrateMeetsTheTrackingTarget) {
  const TempDir dir("pattern");
  const auto calibrate = [&](const std::string& epochs, bool pattern) {
    std::vector<std::string> args = {
        "calibrate", "--anchors", data("anchors.csv"), "--ranges", data("dynamic_mid_ranges.csv"),
        "--height",  "0.964",     "--epochs",          epochs};
    if (pattern) args.insert(args.end(), {"--pattern", "heading"});
    const CommandResult c = run_dcoupling(args);
    EXPECT_EQ(c.exit_code, 0) << c.err;
    return c;
  };
  const CommandResult plain = calibrate("0:645", false), patterned = calibrate("0:645", true);
  // The constant rows are those without the pattern; 4 rows per tag follow.
  ASSERT_EQ(patterned.out.substr(0, plain.out.size()), plain.out);
  const std::string extra = patterned.out.substr(plain.out.size());
  EXPECT_EQ(std::count(extra.begin(), extra.end(), '\n'), 12);
  EXPECT_EQ(extra.substr(0, 8), "@cos1,0,");
  EXPECT_NE(patterned.err.find("bearing pattern of tag '0'"), std::string::npos) << patterned.err;
  write_file(dir / "plain.csv", plain.out);
  write_file(dir / "pattern.csv", patterned.out);

  std::string tracked_plain, tracked;
  const nlohmann::json before = locate_second_half(dir, dir / "plain.csv", {"--track"}, &tracked_plain);
  const nlohmann::json after = locate_second_half(dir, dir / "pattern.csv", {"--track"}, &tracked);
  EXPECT_NEAR(after["error"]["rmse"].get<double>(), 0.0634, 0.0015);
  EXPECT_LT(after["error"]["rmse"].get<double>(), 0.065);  // the target
  EXPECT_LT(after["error"]["rmse"].get<double>(), before["error"]["rmse"].get<double>() - 0.002);
  EXPECT_LT(after["error"]["max"].get<double>(), 0.30);
  const double nees = after["nees"]["inside_95"];
  EXPECT_GT(nees, 0.80);
  EXPECT_LT(nees, 0.995);
  EXPECT_EQ(after["bearing_pattern"]["tags"], 3);
  EXPECT_EQ(after["bearing_pattern"]["applied"], true);
  EXPECT_EQ(after["bearing_pattern"]["below"], "hold");            // --pattern-below's default
  EXPECT_EQ(after["bearing_pattern"]["below_min_speed"], "hold");  // the older spelling, for one release
  EXPECT_FALSE(before.contains("bearing_pattern"));
  const nlohmann::json nlos =
      locate_second_half(dir, dir / "pattern.csv", {"--track", "--inject-nlos", "0.05", "--nlos-seed", "1"});
  EXPECT_LT(nlos["error"]["rmse"].get<double>(), 0.075);  // measured 0.0655

  // Held-out third: bias and pattern from epochs 0:430, fixes from 860:.
  write_file(dir / "third.csv", calibrate("0:430", true).out);
  const CommandResult third =
      run_dcoupling({"locate", "--anchors", data("anchors.csv"), "--ranges", data("dynamic_mid_ranges.csv"),
                     "--height", "0.964", "--epochs", "860:", "--bias", (dir / "third.csv").string(),
                     "--track", "--summary", (dir / "third.json").string()});
  ASSERT_EQ(third.exit_code, 0) << third.err;
  const nlohmann::json held_out = read_json(dir / "third.json");
  EXPECT_NEAR(held_out["error"]["rmse"].get<double>(), 0.0604, 0.0015);
  EXPECT_LT(held_out["error"]["rmse"].get<double>(), 0.065);

  // Single-epoch fixes have no heading: the pattern rows change nothing and say so.
  std::string single_plain, single;
  locate_second_half(dir, dir / "plain.csv", {}, &single_plain);
  const nlohmann::json single_summary = locate_second_half(dir, dir / "pattern.csv", {}, &single);
  EXPECT_EQ(single, single_plain);
  EXPECT_EQ(single_summary["bearing_pattern"]["applied"], false);

  // A zero pattern is no pattern, byte for byte.
  std::string zero = plain.out;
  for (const char* term : {"@cos1", "@sin1", "@cos2", "@sin2"})
    for (const char* tag : {"0", "1", "2"}) zero += std::string(term) + "," + tag + ",0,1,\n";
  write_file(dir / "zero.csv", zero);
  std::string tracked_zero;
  locate_second_half(dir, dir / "zero.csv", {"--track"}, &tracked_zero);
  EXPECT_EQ(tracked_zero, tracked_plain);

  // A malformed pattern row: exit 2, located.
  write_file(dir / "bad.csv", plain.out + "@cos1,0,0.01,1,\n");
  const CommandResult bad =
      run_dcoupling({"locate", "--anchors", data("anchors.csv"), "--ranges", data("dynamic_mid_ranges.csv"),
                     "--height", "0.964", "--bias", (dir / "bad.csv").string(), "--track"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(
      bad.err.find("bad.csv:26:1: anchor_id: expected all four pattern terms @cos1, @sin1, @cos2, @sin2 "
                   "for tag '0', got only @cos1 (missing @sin1, @cos2, @sin2)"),
      std::string::npos)
      << bad.err;
}

TEST(TrackCli, RobustOffRestoresTheOldPositions) {
  const CommandResult r =
      run_dcoupling({"locate", "--anchors", data("anchors.csv"), "--ranges", data("static_0814_ranges.csv"),
                     "--height", "0.964", "--robust", "off"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("rmse 0.155"), std::string::npos) << r.err;  // the documented linear RMSE
  EXPECT_EQ(header_of(r.out), "t,epoch,tag_id,x,y,cov_xx,cov_xy,cov_yy,rejected,err");
}

TEST(TrackCli, BadTrackingOptionsExit2) {
  const CommandResult both =
      run_dcoupling({"locate", "--anchors", data("anchors.csv"), "--ranges", data("static_0814_ranges.csv"),
                     "--height", "0.964", "--track", "--refine"});
  EXPECT_EQ(both.exit_code, 2);
  EXPECT_NE(both.err.find("error: --refine: expected single-epoch fixes (--track fits the ranges itself)"),
            std::string::npos)
      << both.err;
  const CommandResult extra =
      run_dcoupling({"locate", "--anchors", data("anchors.csv"), "--ranges", data("static_0814_ranges.csv"),
                     "--height", "0.964", "--inject-nlos", "0.1", "--nlos-extra", "3:1"});
  EXPECT_EQ(extra.exit_code, 2);
  EXPECT_NE(extra.err.find("error: --nlos-extra: expected MIN:MAX with 0 <= MIN <= MAX (metres), got 3:1"),
            std::string::npos)
      << extra.err;
}

TEST(TrackCli, TimeGoingBackwardsIsRefusedWithItsLine) {
  // Ten epochs 0.1 s apart, then one 5 s earlier: the filter would take dt = 0 and shrink its
  // covariance at the jump, so tracking refuses the row; single-epoch fixes do not care.
  const TempDir dir("backwards");
  write_file(dir / "a.csv", "anchor_id,x,y\na,0,0\nb,4,0\nc,4,4\nd,0,4\n");
  std::string ranges = "t,epoch,anchor_id,tag_id,range\n";
  const double corners[4][2] = {{0, 0}, {4, 0}, {4, 4}, {0, 4}};
  for (int k = 0; k < 11; ++k)
    for (int a = 0; a < 4; ++a)
      ranges += std::to_string(k < 10 ? 0.1 * k : -4.0) + "," + std::to_string(k) + "," +
                std::string(1, static_cast<char>('a' + a)) + ",t," +
                std::to_string(std::hypot(1.0 - corners[a][0], 2.0 - corners[a][1])) + "\n";
  write_file(dir / "r.csv", ranges);
  const std::string a = (dir / "a.csv").string(), r = (dir / "r.csv").string();
  const CommandResult tracked = run_dcoupling({"locate", "--anchors", a, "--ranges", r, "--track"});
  EXPECT_EQ(tracked.exit_code, 2);
  EXPECT_NE(
      tracked.err.find(r + ":42: t: expected times that do not go backwards for a tracked tag (tag 't' was "
                           "at t = 0.9; epoch 10), got -4"),
      std::string::npos)
      << tracked.err;
  EXPECT_EQ(run_dcoupling({"locate", "--anchors", a, "--ranges", r}).exit_code, 0);
}

TEST(TrackCli, TrackingUncalibratedRangesSuggestsCalibrate) {
  // Raw ranges carry per-pair biases of 0.1-0.3 m: the tracker's innovations show it (mean
  // nu^2 / S about 1.2 against about 0.2 with the bias table), and the summary says so.
  const TempDir dir("uncalibrated");
  const std::vector<std::string> raw = {
      "locate",   "--anchors", data("anchors.csv"), "--ranges", data("dynamic_mid_ranges.csv"),
      "--height", "0.964",     "--epochs",          "645:",     "--track"};
  const CommandResult r = run_dcoupling(raw);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("the ranges look biased"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("dcoupling calibrate"), std::string::npos) << r.err;
  std::vector<std::string> calibrated = raw;
  calibrated.push_back("--bias");
  calibrated.push_back(first_half_bias(dir).string());
  const CommandResult c = run_dcoupling(calibrated);
  ASSERT_EQ(c.exit_code, 0) << c.err;
  EXPECT_EQ(c.err.find("look biased"), std::string::npos) << c.err;
}

TEST(SurveyCli, SurveyedAnchorsLocateTheStaticRunsBetterThanHandSurveyed) {
  const TempDir dir("survey");
  const CommandResult s =
      run_dcoupling({"survey", "--ranges", data("dynamic_mid_ranges.csv"), "--anchor-height", "1.044",
                     "--tag-height", "0.964", "--prior", data("anchors.csv"), "--out",
                     (dir / "a.csv").string(), "--summary", (dir / "s.json").string()});
  ASSERT_EQ(s.exit_code, 0) << s.err;
  const nlohmann::json summary = read_json(dir / "s.json");
  EXPECT_EQ(summary["ranges_used"], 30984);
  EXPECT_TRUE(summary["converged"].get<bool>());
  EXPECT_LT(summary["prior_rmsd"].get<double>(), 0.25);  // 0.19: the survey absorbs the range bias
  EXPECT_EQ(header_of(read_file(dir / "a.csv")), "anchor_id,x,y,z");
  const auto locate = [&](const std::string& anchors) {
    const CommandResult r =
        run_dcoupling({"locate", "--anchors", anchors, "--ranges", data("static_0814_ranges.csv"), "--height",
                       "0.964", "--summary", (dir / "l.json").string()});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return read_json(dir / "l.json")["error"]["rmse"].get<double>();
  };
  const double surveyed = locate((dir / "a.csv").string()), hand = locate(data("anchors.csv"));
  EXPECT_LT(surveyed, 0.11);
  EXPECT_GT(hand, 0.15);
  // Without a prior: the gauge frame, the same shape.
  const CommandResult free = run_dcoupling({"survey", "--ranges", data("dynamic_mid_ranges.csv"),
                                            "--anchor-height", "1.044", "--tag-height", "0.964"});
  ASSERT_EQ(free.exit_code, 0) << free.err;
  EXPECT_EQ(free.out.substr(0, free.out.find('\n', 16) + 1), "anchor_id,x,y,z\n0,0,0,1.044\n");
}

TEST(SurveyCli, BadDataNamesTheAnchorAndExits2) {
  const TempDir dir("survey_bad");
  std::string ranges = "t,epoch,anchor_id,tag_id,range\n";
  const double xs[6][2] = {{0.5, 0.5}, {1.5, 0.7}, {1.0, 2.0}, {2.5, 1.5}, {0.7, 2.6}, {2.0, 2.2}};
  const double anchors[4][2] = {{0, 0}, {3, 0}, {3, 3}, {0, 3}};
  for (int k = 0; k < 6; ++k)
    for (int a = 0; a < 4; ++a) {
      if (a == 3 && k >= 2) continue;  // anchor "d" heard twice only
      const double r = std::hypot(xs[k][0] - anchors[a][0], xs[k][1] - anchors[a][1]);
      ranges += std::to_string(k) + "," + std::to_string(k) + "," +
                std::string(1, static_cast<char>('a' + a)) + ",t," + std::to_string(r) + "\n";
    }
  write_file(dir / "r.csv", ranges);
  const CommandResult r = run_dcoupling({"survey", "--ranges", (dir / "r.csv").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("r.csv: anchor 'd': expected ranges from at least 3 tag positions"), std::string::npos)
      << r.err;
  write_file(dir / "bad.csv", "t,epoch,anchor_id,tag_id,range\n0,0,a,t,far\n");
  const CommandResult bad = run_dcoupling({"survey", "--ranges", (dir / "bad.csv").string()});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("bad.csv:2:9: range: expected a number (metres), got 'far'"), std::string::npos)
      << bad.err;
  write_file(dir / "aa.csv", "anchor_a,anchor_b,range\na,zz,3\n");
  const CommandResult aa = run_dcoupling(
      {"survey", "--ranges", (dir / "r.csv").string(), "--anchor-ranges", (dir / "aa.csv").string()});
  EXPECT_EQ(aa.exit_code, 2);
  EXPECT_NE(
      aa.err.find("aa.csv:2:3: anchor_b: expected one of the anchors in the ranges (a, b, c, d), got 'zz'"),
      std::string::npos)
      << aa.err;
  const CommandResult prior = run_dcoupling(
      {"survey", "--ranges", data("dynamic_mid_ranges.csv"), "--prior", (dir / "aa.csv").string()});
  EXPECT_EQ(prior.exit_code, 2);
  EXPECT_FALSE(fs::exists(dir / "never.csv"));
}

// --rigid-body: the three tags of the trolley (data/uwb-planar/tag_offsets_body.csv) tracked as
// one planar pose. The rigid-body tracker's target: <= 0.055 m with NEES 0.90-0.98 on
// both held-out protocols; measured --track 0.0515 / 0.0550 m (NEES 0.957 / 0.899), --smooth
// 0.0498 / 0.0534 m (NEES 0.974 / 0.923), against 0.0604 / 0.0634 m per tag.
TEST(TrackCli, RigidBodyTracksTheTrolleyWithinTheTighterTarget) {
  const TempDir dir("rigid");
  const auto calibrate = [&](const std::string& epochs) {
    const CommandResult c = run_dcoupling({"calibrate", "--anchors", data("anchors.csv"), "--ranges",
                                           data("dynamic_mid_ranges.csv"), "--height", "0.964", "--epochs",
                                           epochs, "--pattern", "heading"});
    EXPECT_EQ(c.exit_code, 0) << c.err;
    write_file(dir / ("bias" + epochs.substr(2) + ".csv"), c.out);
    return (dir / ("bias" + epochs.substr(2) + ".csv")).string();
  };
  const std::string third = calibrate("0:430"), half = calibrate("0:645");
  const auto locate = [&](const std::string& epochs, const std::string& bias, const std::string& mode,
                          std::string* out = nullptr, const std::vector<std::string>& extra = {}) {
    std::vector<std::string> args = {"locate",
                                     "--anchors",
                                     data("anchors.csv"),
                                     "--ranges",
                                     data("dynamic_mid_ranges.csv"),
                                     "--height",
                                     "0.964",
                                     "--epochs",
                                     epochs,
                                     "--bias",
                                     bias,
                                     "--rigid-body",
                                     data("tag_offsets_body.csv"),
                                     mode,
                                     "--summary",
                                     (dir / "s.json").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    const CommandResult r = run_dcoupling(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    if (out) *out = r.out;
    return read_json(dir / "s.json");
  };
  std::string rows;
  const nlohmann::json held_out = locate("860:", third, "--track", &rows);
  EXPECT_NEAR(held_out["error"]["rmse"].get<double>(), 0.0515, 0.001);
  EXPECT_EQ(held_out["fixes"]["located"], 1293);
  EXPECT_EQ(held_out["rigid_body"]["tags"], 3);
  EXPECT_EQ(header_of(rows), "t,epoch,tag_id,x,y,vx,vy,cov_xx,cov_xy,cov_yy,rejected,err");
  const nlohmann::json second = locate("645:", half, "--track");
  EXPECT_NEAR(second["error"]["rmse"].get<double>(), 0.0550, 0.001);
  for (const auto& [epochs, bias] : {std::pair{"860:", third}, std::pair{"645:", half}}) {
    // Offline, and with a fixed lag of 0.5 s (each fix written half a second later).
    for (const std::vector<std::string>& lag : {std::vector<std::string>{}, {"--smooth-lag", "0.5"}}) {
      const nlohmann::json smoothed = locate(epochs, bias, "--smooth", nullptr, lag);
      EXPECT_LE(smoothed["error"]["rmse"].get<double>(), 0.055) << epochs << " lag " << lag.size();
      EXPECT_GE(smoothed["nees"]["inside_95"].get<double>(), 0.90) << epochs;
      EXPECT_LE(smoothed["nees"]["inside_95"].get<double>(), 0.98) << epochs;
      EXPECT_EQ(smoothed.contains("smooth_lag"), !lag.empty());
    }
  }

  // A tag the body file does not list, and the options it needs: exit 2, located.
  write_file(dir / "two.csv", "tag_id,x_body,y_body\n0,-0.0689,-0.1423\n1,-0.0750,0.1402\n");
  const CommandResult stranger =
      run_dcoupling({"locate", "--anchors", data("anchors.csv"), "--ranges", data("dynamic_mid_ranges.csv"),
                     "--height", "0.964", "--track", "--rigid-body", (dir / "two.csv").string()});
  EXPECT_EQ(stranger.exit_code, 2);
  EXPECT_NE(stranger.err.find("dynamic_mid_ranges.csv:4: tag_id: expected a tag of the rigid body in " +
                              (dir / "two.csv").string() + ", got '2'"),
            std::string::npos)
      << stranger.err;
  const CommandResult single =
      run_dcoupling({"locate", "--anchors", data("anchors.csv"), "--ranges", data("dynamic_mid_ranges.csv"),
                     "--height", "0.964", "--rigid-body", data("tag_offsets_body.csv")});
  EXPECT_EQ(single.exit_code, 2);
  EXPECT_NE(
      single.err.find("error: --rigid-body: expected only with --track or --smooth, got single-epoch fixes"),
      std::string::npos)
      << single.err;
  write_file(dir / "one.csv", "tag_id,x_body,y_body\n0,0,0\n");
  const CommandResult one =
      run_dcoupling({"locate", "--anchors", data("anchors.csv"), "--ranges", data("dynamic_mid_ranges.csv"),
                     "--height", "0.964", "--track", "--rigid-body", (dir / "one.csv").string()});
  EXPECT_EQ(one.exit_code, 2);
  EXPECT_NE(one.err.find("one.csv: tag_id: expected at least two tags"), std::string::npos) << one.err;
}

// The default solver (schur: the survey's own Levenberg-Marquardt, positions eliminated one at a
// time) gives Ceres' anchors on the shipped recording: measured 2.3e-8 m apart without a prior
// and 9.5e-9 m with it on all of dynamic_mid; here its first 300 epochs.
TEST(SurveyCli, DefaultSolverGivesCeresAnchorsOnTheRecording) {
  if (!DCOUPLING_TEST_CERES) GTEST_SKIP() << "built without Ceres (DCOUPLING_WITH_CERES=OFF or not found)";
  const TempDir dir("schur");
  std::vector<std::vector<double>> anchors;
  for (const std::string solver : {"", "ceres"}) {
    const fs::path out = dir / (solver + "a.csv");
    std::vector<std::string> args{"survey",
                                  "--ranges",
                                  data("dynamic_mid_ranges.csv"),
                                  "--anchor-height",
                                  "1.044",
                                  "--tag-height",
                                  "0.964",
                                  "--epochs",
                                  "0:300",
                                  "--out",
                                  out.string(),
                                  "--summary",
                                  (dir / "s.json").string()};
    if (!solver.empty()) args.insert(args.end(), {"--solver", solver});
    const CommandResult r = run_dcoupling(args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(read_json(dir / "s.json")["converged"].get<bool>());
    EXPECT_EQ(read_json(dir / "s.json")["solver"], solver.empty() ? "schur" : solver);
    std::istringstream rows(read_file(out));
    std::string line;
    std::getline(rows, line);  // header anchor_id,x,y,z
    std::vector<double> values;
    while (std::getline(rows, line)) {
      std::istringstream fields(line);
      std::string id, x, y;
      std::getline(fields, id, ',');
      std::getline(fields, x, ',');
      std::getline(fields, y, ',');
      values.push_back(std::stod(x));
      values.push_back(std::stod(y));
    }
    anchors.push_back(values);
  }
  ASSERT_EQ(anchors[0].size(), 16u);
  ASSERT_EQ(anchors[1].size(), 16u);
  // Both stop at a relative cost change of 1e-10: on 300 epochs that leaves 1e-6 m between them.
  for (std::size_t i = 0; i < 16; ++i) EXPECT_NEAR(anchors[1][i], anchors[0][i], 1e-5) << i;
}

// --solver: schur or ceres; ceres in a build without Ceres is refused (exit 2, nothing written)
// with a message that says why and what to do; an unknown solver is refused by the parser.
TEST(SurveyCli, SolverChoiceIsCheckedAndCeresRefusedWithoutIt) {
  const TempDir dir("solver");
  const CommandResult bad =
      run_dcoupling({"survey", "--ranges", data("dynamic_mid_ranges.csv"), "--anchor-height", "1.044",
                     "--tag-height", "0.964", "--solver", "gauss"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--solver: gauss not in {schur,ceres}"), std::string::npos) << bad.err;
  const CommandResult ceres = run_dcoupling({"survey", "--ranges", data("dynamic_mid_ranges.csv"),
                                             "--anchor-height", "1.044", "--tag-height", "0.964", "--epochs",
                                             "0:40", "--solver", "ceres", "--out", (dir / "a.csv").string()});
  if (DCOUPLING_TEST_CERES) {
    EXPECT_EQ(ceres.exit_code, 0) << ceres.err;
    return;
  }
  EXPECT_EQ(ceres.exit_code, 2);
  EXPECT_NE(ceres.err.find("--solver: expected schur (this dcoupling was built without Ceres"),
            std::string::npos)
      << ceres.err;
  EXPECT_NE(ceres.err.find("libdcoupling_survey_solver.so"), std::string::npos) << ceres.err;
  EXPECT_FALSE(fs::exists(dir / "a.csv"));
}
