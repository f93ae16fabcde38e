// `dcoupling locate` and `dcoupling calibrate`: range-only localization of CSV recordings.
#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <iostream>
#include <optional>

#include "command.hpp"
#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/estimation/distance_coupled_estimator.hpp"
#include "dcoupling/io/detail/localization_json.hpp"
#include "dcoupling/io/localization_pipeline.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/io/output_files.hpp"
#include "number_checks.hpp"

namespace dcoupling::cli {
namespace {

struct LocateArgs {
  std::string anchors, ranges = "-", weights, bias, rigid_body, summary, epochs, times;
  std::optional<double> height;
  int dimension = 0;
  bool refine = false, skip_bad = false;
  double min_flatness = LocalizerOptions{}.min_flatness;
  bool track = false, smooth = false;
  std::optional<std::string> smooth_covariance;
  std::optional<double> smooth_lag;
  std::string robust = "on";
  double robust_threshold = LocalizerOptions{}.robust_threshold;
  std::optional<double> range_sigma;
  double process_noise = TrackerOptions{}.process_noise;
  double gate = TrackerOptions{}.gate;
  std::optional<double> inject_nlos;
  std::optional<std::uint64_t> nlos_seed;
  std::optional<std::string> nlos_extra;
  std::string pattern = "off";          // calibrate: off or heading
  std::string pattern_harmonics = "2";  // calibrate: 2 or 1,2
  double pattern_min_speed = TrackerOptions{}.pattern_min_speed;
  std::string pattern_below = "hold";  // locate: hold or off
  std::string pattern_jacobian = "on";
  bool tdoa = false;
  std::optional<std::string> simulate;  // locate: twr or tdoa
  double simulate_sigma = MeasurementSimulation{}.sigma;
  std::uint64_t simulate_seed = MeasurementSimulation{}.seed;
  std::string simulate_pairs = "chain";
};

void warn(const std::string& message) { std::cerr << "warning: " << message << "\n"; }

io::EpochWindow parse_window(const std::string& epochs, const std::string& times) {
  io::EpochWindow window;
  if (!epochs.empty()) io::EpochWindow::parse_epochs(epochs, window);
  if (!times.empty()) io::EpochWindow::parse_times(times, window);
  return window;
}

std::optional<std::pair<double, double>> parse_nlos_extra(const std::optional<std::string>& extra) {
  if (!extra) return std::nullopt;
  const std::string& text = *extra;
  const auto colon = text.find(':');
  try {
    if (colon == std::string::npos) throw std::invalid_argument("no colon");
    return std::pair{std::stod(text.substr(0, colon)), std::stod(text.substr(colon + 1))};
  } catch (const std::exception&) {
    throw InvalidInput("--nlos-extra", "MIN:MAX in metres", "'" + text + "'");
  }
}

// `locate --simulate twr|tdoa`: measurements from the truth of --ranges instead of positions.
int run_simulate(const LocateArgs& args) {
  for (const auto& [given, flag] :
       {std::pair{args.track, "--track"}, std::pair{args.smooth, "--smooth"},
        std::pair{args.refine, "--refine"}, std::pair{args.tdoa, "--tdoa"},
        std::pair{!args.bias.empty(), "--bias"}, std::pair{!args.weights.empty(), "--weights"},
        std::pair{!args.rigid_body.empty(), "--rigid-body"}, std::pair{!args.summary.empty(), "--summary"}})
    if (given)
      throw InvalidInput("--simulate", "no localization option (it writes measurements, not positions)",
                         flag);
  io::SimulateSettings settings;
  settings.tdoa = *args.simulate == "tdoa";
  settings.simulation.sigma = args.simulate_sigma;
  settings.simulation.seed = args.simulate_seed;
  settings.simulation.pairs = args.simulate_pairs == "star" ? TdoaPairs::star : TdoaPairs::chain;
  LocateRequest outliers;  // the NLOS options' rules are the request's
  outliers.inject_nlos = args.inject_nlos;
  outliers.nlos_seed = args.nlos_seed;
  outliers.nlos_extra = parse_nlos_extra(args.nlos_extra);
  outliers.validate(0, 0, cli_spelling);
  settings.simulation.nlos = outliers.nlos();
  settings.tag_height = args.height;
  settings.window = parse_window(args.epochs, args.times);
  const io::AnchorTable anchors = io::read_anchors_csv(args.anchors);
  io::IdIndex tags;
  io::FileSource source(args.ranges);
  io::CsvScanner scanner(source, source.name());
  io::FdSink out(STDOUT_FILENO, "<stdout>");
  io::BadRowPolicy policy(args.skip_bad, warn);
  const io::SimulateSummary summary = io::simulate_stream(anchors, tags, settings, scanner, out, policy);
  std::cerr << "simulate: " << summary.measurements << (settings.tdoa ? " differences (" : " ranges (")
            << (settings.tdoa ? std::string(to_string(settings.simulation.pairs)) + " pairs, "
                              : std::string())
            << "sigma " << settings.simulation.sigma << " m per arrival, seed " << settings.simulation.seed
            << ") from " << summary.fixes - summary.fixes_without_truth << " fixes with truth in "
            << source.name();
  if (settings.simulation.nlos) std::cerr << "; NLOS outliers: " << summary.outliers;
  std::cerr << "\n";
  if (summary.fixes_without_truth)
    std::cerr << "  fixes without truth (left out): " << summary.fixes_without_truth << "\n";
  return kOk;
}

int run_locate(const LocateArgs& args) {
  if (args.simulate) return run_simulate(args);
  LocateRequest request;
  request.tdoa = args.tdoa;
  request.bias = !args.bias.empty();
  request.rigid_body = !args.rigid_body.empty();
  request.height = args.height;
  request.dimension = args.dimension;
  request.refine = args.refine;
  request.min_flatness = args.min_flatness;
  request.robust = args.robust == "on";
  request.robust_threshold = args.robust_threshold;
  request.range_sigma = args.range_sigma;
  request.track = args.track;
  request.smooth = args.smooth;
  if (args.smooth_covariance)
    request.smooth_covariance =
        *args.smooth_covariance == "rts" ? SmoothCovariance::rts : SmoothCovariance::filtered;
  request.smooth_lag = args.smooth_lag;
  request.process_noise = args.process_noise;
  request.gate = args.gate;
  request.pattern_min_speed = args.pattern_min_speed;
  request.pattern_below = args.pattern_below == "hold" ? PatternBelow::hold : PatternBelow::off;
  request.pattern_jacobian = args.pattern_jacobian == "on";
  request.inject_nlos = args.inject_nlos;
  request.nlos_seed = args.nlos_seed;
  request.nlos_extra = parse_nlos_extra(args.nlos_extra);
  // The options first (as a parser would), then the files; the weights' count is checked
  // again with the anchors.
  request.validate(0, 0, cli_spelling);
  const io::AnchorTable anchors = io::read_anchors_csv(args.anchors);
  if (!args.weights.empty()) request.weights = io::read_weights_csv(args.weights, anchors);
  io::LocateStreamSettings settings = io::locate_settings(request, anchors, cli_spelling);
  settings.window = parse_window(args.epochs, args.times);

  io::IdIndex tags;
  std::optional<RangeBias> bias;
  if (!args.bias.empty()) {
    bias = io::read_bias_csv(args.bias, anchors, tags);
    settings.bias = &*bias;
    settings.bias_file = args.bias;
  }
  std::optional<RigidBody> body;
  if (!args.rigid_body.empty()) {
    body = io::read_rigid_body_csv(args.rigid_body, tags);
    settings.rigid_body = &*body;
    settings.rigid_body_file = args.rigid_body;
  }
  io::FileSource source(args.ranges);
  io::CsvScanner scanner(source, source.name());
  io::FdSink out(STDOUT_FILENO, "<stdout>");
  io::BadRowPolicy policy(args.skip_bad, warn);
  const io::LocateSummary summary = io::locate_stream(anchors, tags, settings, scanner, out, policy, warn);
  if (policy.unreported())
    warn(std::to_string(policy.unreported()) + " more bad rows skipped (see the counts)");
  std::cerr << io::format_summary(summary);
  if (!args.summary.empty()) io::write_file_atomically(args.summary, io::to_json(summary).dump(2) + "\n");
  return kOk;
}

int run_calibrate(const LocateArgs& args) {
  const io::AnchorTable anchors = io::read_anchors_csv(args.anchors);
  CalibrateRequest request;
  request.dimension = args.dimension;
  request.height = args.height;
  request.pattern = args.pattern == "heading";
  request.pattern_harmonics = args.pattern_harmonics == "1,2" ? std::vector<int>{1, 2} : std::vector<int>{2};
  request.pattern_min_speed = args.pattern_min_speed;
  io::CalibrateSettings settings = io::calibrate_settings(request, anchors.dimension(), cli_spelling);
  settings.window = parse_window(args.epochs, args.times);
  io::IdIndex tags;
  io::FileSource source(args.ranges);
  io::CsvScanner scanner(source, source.name());
  io::BadRowPolicy policy(args.skip_bad, warn);
  const io::CalibrateResult result = io::calibrate_stream(anchors, tags, settings, scanner, policy);
  if (policy.unreported()) warn(std::to_string(policy.unreported()) + " more bad rows skipped");
  const std::string text = io::calibration_table(result, settings, anchors, tags, source.name());
  io::FdSink out(STDOUT_FILENO, "<stdout>");
  out.write(text);
  double lo = result.pairs.front().bias, hi = lo;
  for (const auto& p : result.pairs) lo = std::min(lo, p.bias), hi = std::max(hi, p.bias);
  std::cerr << "calibrate: " << result.pairs.size() << " (anchor, tag) biases from " << result.rows_used
            << " ranges in " << result.epochs << " epochs of " << source.name() << " (true distance "
            << result.truth_model << "); bias " << lo << " to " << hi << " m\n";
  if (result.epochs_outside_window)
    std::cerr << "  outside the window: " << result.epochs_outside_window << " epochs\n";
  if (result.rows_without_truth)
    std::cerr << "  ranges without ground truth: " << result.rows_without_truth << "\n";
  if (result.bad_rows) std::cerr << "  bad rows skipped: " << result.bad_rows << "\n";
  for (const auto& p : result.patterns)
    std::cerr << "  bearing pattern of tag '" << tags.id(p.tag) << "': " << p.samples
              << " moving ranges, residual RMS " << p.rms_before << " -> " << p.rms_after << " m\n";
  for (int tag : result.pattern_skipped)
    std::cerr << "  warning: no bearing pattern for tag '" << tags.id(tag)
              << "' (too few moving ranges spread in bearing)\n";
  return kOk;
}

void add_common(CLI::App* cmd, LocateArgs& args) {
  cmd->add_option("--anchors", args.anchors, "Anchors CSV: anchor_id,x,y[,z]")->required();
  cmd->add_option("--ranges", args.ranges,
                  "Ranges CSV: t,epoch,anchor_id,tag_id,range[,gt_x,gt_y[,gt_z]] (default: standard input)");
  cmd->add_option("--epochs", args.epochs, "Only epochs FROM:TO (TO excluded; either side may be empty)");
  cmd->add_option("--time", args.times, "Only epochs whose t is in FROM:TO (TO excluded)");
  cmd->add_flag("--skip-bad", args.skip_bad, "Skip bad rows with a warning (counted) instead of stopping");
}

// The single-epoch solve: its height or dimension, refinement, weights and bias, degeneracy, the summary.
void add_fix_options(CLI::App* cmd, LocateArgs& args) {
  cmd->add_option("--height", args.height, "Known tag height Z: solve x, y in the plane (horizontal ranges)");
  cmd->add_option("--dimension", args.dimension, "Coordinates to solve: 2 or 3 (default: the anchors')");
  cmd->add_flag("--refine", args.refine, "Gauss-Newton on the range residuals after the linear estimate");
  cmd->add_option("--weights", args.weights,
                  "Per-anchor range sigma CSV anchor_id,sigma (weights the refinement; needs --refine)");
  cmd->add_option("--bias", args.bias,
                  "Per-pair bias CSV anchor_id,tag_id,bias (from calibrate) to subtract");
  cmd->add_option("--summary", args.summary, "Write the summary as JSON to this file");
  cmd->add_option("--min-flatness", args.min_flatness,
                  "Anchor sets flatter than this (least / largest principal spread) are degenerate");
}

// Tracking and smoothing (--track, --smooth) and the range sigma they and the covariance columns use.
void add_tracking_options(CLI::App* cmd, LocateArgs& args) {
  cmd->add_flag("--track", args.track,
                "Track each tag with an EKF on the ranges (constant velocity, NLOS gate); adds vx,vy");
  cmd->add_flag("--smooth", args.smooth,
                "Track, then RTS-smooth each tag offline (rows written at the end of input)");
  cmd->add_option(
         "--smooth-covariance", args.smooth_covariance,
         "Covariance of smoothed fixes: filtered (the forward filter's, default: honest on real ranges, "
         "whose errors are correlated over seconds) or rts (the smoother's own, for white errors)")
      ->check(CLI::IsMember({"filtered", "rts"}));
  cmd->add_option("--smooth-lag", args.smooth_lag,
                  "With --smooth: a fixed-lag smoother, each fix written once its track is this many seconds "
                  "further (default: the whole track at the end of input)");
  cmd->add_option("--rigid-body", args.rigid_body,
                  "Tracking: tag offsets on one platform, CSV tag_id,x_body,y_body (metres, body frame): "
                  "track the platform's planar pose from all its tags' ranges (needs --track or --smooth)");
  cmd->add_option("--process-noise", args.process_noise,
                  "Tracking: white-acceleration spectral density q (m^2/s^3)")
      ->capture_default_str();
  cmd->add_option("--range-sigma", args.range_sigma,
                  "Range standard deviation (m): covariance columns and tracker (default 0.09 single-epoch, "
                  "0.12 tracking)");
  cmd->add_option("--gate", args.gate, "Tracking: innovation gate in standard deviations (0: no gating)")
      ->capture_default_str();
}

// Outliers: the robust single-epoch test and injected NLOS errors.
void add_outlier_options(CLI::App* cmd, LocateArgs& args) {
  cmd->add_option("--robust", args.robust,
                  "Robust single-epoch fixes with >= n+2 anchors: on (default) or off")
      ->check(CLI::IsMember({"on", "off"}));
  cmd->add_option("--robust-threshold", args.robust_threshold,
                  "Robust test: reject a range whose leave-one-out prediction error exceeds this (m)")
      ->capture_default_str();
  cmd->add_option("--inject-nlos", args.inject_nlos,
                  "Add NLOS error to this fraction of the ranges (seeded; for measurements)");
  cmd->add_option("--nlos-seed", args.nlos_seed, "Seed of --inject-nlos (default 1)");
  cmd->add_option("--nlos-extra", args.nlos_extra, "Extra NLOS length MIN:MAX, uniform (m; default 0.5:3)");
}

// A bearing pattern in --bias while tracking.
void add_pattern_options(CLI::App* cmd, LocateArgs& args) {
  cmd->add_option("--pattern-min-speed", args.pattern_min_speed,
                  "Tracking with a bearing pattern in --bias: speed (m/s) above which the track's velocity "
                  "gives the heading")
      ->capture_default_str();
  cmd->add_option("--pattern-below", args.pattern_below,
                  "Tracking with a bearing pattern, below --pattern-min-speed: hold the last heading or off "
                  "(constants only)")
      ->capture_default_str()
      ->check(CLI::IsMember({"hold", "off"}));
  cmd->add_option("--pattern-jacobian", args.pattern_jacobian,
                  "Tracking with a bearing pattern: include its dependence on position (through the "
                  "bearing) in the measurement Jacobian: on or off")
      ->capture_default_str()
      ->check(CLI::IsMember({"on", "off"}));
}

// Range differences in, or simulated measurements out.
void add_tdoa_and_simulation_options(CLI::App* cmd, LocateArgs& args) {
  cmd->add_flag("--tdoa", args.tdoa,
                "Range differences instead of ranges: --ranges is t,epoch,anchor_a,anchor_b,tag_id,tdoa "
                "(tdoa = d_b - d_a, metres, as Bitcraze LPS TDoA2/3)");
  cmd->add_option(
         "--simulate", args.simulate,
         "Write simulated measurements instead of positions: twr (ranges) or tdoa (differences) "
         "from the ground truth of --ranges, with its epochs and anchors; outliers with --inject-nlos")
      ->check(CLI::IsMember({"twr", "tdoa"}));
  cmd->add_option("--simulate-sigma", args.simulate_sigma,
                  "--simulate: Gaussian error per arrival (m; a difference has sqrt(2) times it)")
      ->capture_default_str()
      ->check(nonnegative_number());
  cmd->add_option("--simulate-seed", args.simulate_seed, "--simulate: seed of the errors")
      ->capture_default_str();
  cmd->add_option(
         "--simulate-pairs", args.simulate_pairs,
         "--simulate tdoa: chain (consecutive anchors, as TDoA2 slots) or star (each against the first)")
      ->capture_default_str()
      ->check(CLI::IsMember({"chain", "star"}));
}

}  // namespace

void register_locate(CLI::App* cmd, Action& action) {
  auto args = std::make_shared<LocateArgs>();
  add_common(cmd, *args);
  // The rules between options and their ranges are LocateRequest::validate()'s, numbers'
  // ranges included (one home for the command line and Python, the same messages): here only
  // what parses text (numbers, the words of an enumeration). --simulate-sigma is the
  // simulation's, checked here.
  add_fix_options(cmd, *args);
  add_tracking_options(cmd, *args);
  add_outlier_options(cmd, *args);
  add_pattern_options(cmd, *args);
  add_tdoa_and_simulation_options(cmd, *args);
  cmd->callback([&action, args] { action = [args] { return run_locate(*args); }; });
}

void register_calibrate(CLI::App* cmd, Action& action) {
  auto args = std::make_shared<LocateArgs>();
  add_common(cmd, *args);
  cmd->add_option("--height", args->height,
                  "Tag height Z for the true distance when the ranges have no gt_z");
  cmd->add_option("--dimension", args->dimension,
                  "2: true distances horizontal (anchors' z ignored) unless --height; or 3");
  cmd->add_option("--pattern", args->pattern,
                  "heading: also fit a per-tag bearing pattern (heading from the ground-truth path), "
                  "written as @cos1,@sin1,@cos2,@sin2 rows")
      ->capture_default_str()
      ->check(CLI::IsMember({"off", "heading"}));
  cmd->add_option("--pattern-harmonics", args->pattern_harmonics,
                  "With --pattern: the harmonics of the bearing fitted, 2 (cos 2b, sin 2b) or 1,2 (also "
                  "cos b, sin b, which trade with a tag offset and did not hold from one recording window to "
                  "the next)")
      ->capture_default_str()
      ->check(CLI::IsMember({"2", "1,2"}));
  cmd->add_option("--pattern-min-speed", args->pattern_min_speed,
                  "With --pattern: fit only fixes moving faster than this (m/s)")
      ->capture_default_str();
  cmd->callback([&action, args] { action = [args] { return run_calibrate(*args); }; });
}

}  // namespace dcoupling::cli
