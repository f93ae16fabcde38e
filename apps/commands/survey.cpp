// `dcoupling survey`: anchor positions (and the tag path) from ranges alone.
#include <unistd.h>

#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "command.hpp"
#include "dcoupling/io/localization_survey.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/io/output_files.hpp"

namespace dcoupling::cli {
namespace {

struct SurveyArgs {
  std::string ranges = "-", prior, anchor_ranges, out, summary, loss = "huber", epochs, times;
  int dimension = 2;
  std::optional<double> anchor_height, tag_height;
  double loss_scale = SurveyOptions{}.loss_scale;
  bool skip_bad = false;
};

void warn(const std::string& message) { std::cerr << "warning: " << message << "\n"; }

int run_survey(const SurveyArgs& args) {
  if (args.dimension == 3 && (args.anchor_height || args.tag_height))
    throw std::invalid_argument("--anchor-height/--tag-height: expected only with --dimension 2 (planar), got --dimension 3");
  std::optional<io::AnchorTable> prior;
  if (!args.prior.empty()) {
    prior = io::read_anchors_csv(args.prior);
    if (prior->dimension() < args.dimension)
      throw std::invalid_argument(args.prior + ": expected anchors with " + std::to_string(args.dimension) +
                                  " coordinates for a " + std::to_string(args.dimension) + "-D survey, got " +
                                  std::to_string(prior->dimension()));
  }
  io::EpochWindow window;
  if (!args.epochs.empty()) io::EpochWindow::parse_epochs(args.epochs, window);
  if (!args.times.empty()) io::EpochWindow::parse_times(args.times, window);
  io::FileSource source(args.ranges);
  io::CsvScanner scanner(source, source.name());
  io::BadRowPolicy policy(args.skip_bad, warn);
  io::SurveyInput input;
  io::read_survey_ranges(scanner, prior ? &*prior : nullptr, policy, window, input);
  SurveyProblem& problem = input.problem;
  problem.dimension = args.dimension;
  problem.anchor_height = args.anchor_height.value_or(0.0);
  problem.tag_height = args.tag_height.value_or(args.anchor_height.value_or(0.0));
  if (prior) problem.prior = Eigen::MatrixXd(prior->positions.topRows(args.dimension));
  if (!args.anchor_ranges.empty()) problem.anchor_ranges = io::read_anchor_ranges_csv(args.anchor_ranges, input.anchors);

  SurveyOptions options;
  options.loss = args.loss == "cauchy" ? SurveyLoss::cauchy : SurveyLoss::huber;
  options.loss_scale = args.loss_scale;
  SurveyResult result;
  try {
    result = survey_anchors(problem, options);
  } catch (const SurveyDataError& e) {
    // The core names anchors by index; say the id from the file.
    std::string message = e.what();
    if (e.anchor() >= 0 && e.anchor() < input.anchors.size()) {
      const std::string prefix = "anchor " + std::to_string(e.anchor()) + ": ";
      if (message.rfind(prefix, 0) == 0) message = message.substr(prefix.size());
      message = "anchor '" + input.anchors.id(e.anchor()) + "': " + message;
    }
    throw std::invalid_argument(source.name() + ": " + message);
  }
  const std::optional<double> z = args.dimension == 2 ? args.anchor_height : std::nullopt;
  const std::string csv = io::format_anchors_csv(input.anchors, result.anchors, z);
  if (args.out.empty()) {
    io::FdSink out(STDOUT_FILENO, "<stdout>");
    out.write(csv);
  } else {
    io::write_file_atomically(args.out, csv);
  }

  nlohmann::json j;
  j["ranges"] = source.name();
  j["dimension"] = args.dimension;
  j["anchors"] = input.anchors.size();
  j["positions"] = problem.position_count;
  j["rows"] = {{"read", input.rows_read}, {"bad_skipped", input.bad_rows}, {"outside_window", input.rows_outside_window}};
  j["ranges_used"] = result.ranges_used;
  j["ranges_rejected"] = result.ranges_rejected;
  j["ranges_left_out"] = result.ranges_left_out;
  j["positions_left_out"] = result.positions_left_out;
  j["residual_rms"] = result.residual_rms;
  j["residual_rms_inliers"] = result.residual_rms_inliers;
  j["iterations"] = result.iterations;
  j["starts"] = result.starts;
  j["chosen_start"] = result.chosen_start;
  j["converged"] = result.converged;
  j["termination"] = result.termination;
  j["seconds"] = result.seconds;
  j["loss"] = {{"type", args.loss}, {"scale", args.loss_scale}};
  j["frame"] = prior ? "prior " + args.prior : std::string("gauge: first anchor at the origin, second on +x, third on the +y side");
  if (prior) j["prior_rmsd"] = result.prior_rmsd;
  nlohmann::json per_anchor = nlohmann::json::array();
  static const char* const names[3] = {"x", "y", "z"};
  for (int a = 0; a < input.anchors.size(); ++a) {
    nlohmann::json e{{"anchor_id", input.anchors.id(a)}};
    for (int k = 0; k < args.dimension; ++k) {
      e[names[k]] = result.anchors(k, a);
      const double s = result.anchor_std(k, a);
      e[std::string("std_") + names[k]] = std::isfinite(s) ? nlohmann::json(s) : nlohmann::json(nullptr);
    }
    per_anchor.push_back(e);
  }
  j["anchor_estimates"] = per_anchor;
  if (!args.summary.empty()) io::write_file_atomically(args.summary, j.dump(2) + "\n");

  std::ostringstream os;
  os.precision(4);
  os << "survey: " << input.anchors.size() << " anchors and " << problem.position_count - result.positions_left_out
     << " tag positions from " << result.ranges_used << " ranges of " << source.name() << " (" << args.dimension
     << "-D, " << args.loss << " loss " << args.loss_scale << " m) in " << result.seconds << " s, " << result.iterations
     << " iterations, start " << result.chosen_start + 1 << " of " << result.starts << ": " << result.termination << "\n";
  os << "  residual RMS " << result.residual_rms << " m (inliers " << result.residual_rms_inliers << " m); rejected "
     << result.ranges_rejected << " ranges (|residual| > " << options.reject_factor * options.loss_scale << " m)";
  if (result.positions_left_out)
    os << "; left out " << result.positions_left_out << " positions with too few anchors (" << result.ranges_left_out
       << " ranges)";
  os << "\n";
  if (prior) os << "  aligned to " << args.prior << ": RMS anchor distance " << result.prior_rmsd << " m\n";
  os << "  anchor std (m, " << (prior ? "prior frame" : "gauge frame") << "):";
  for (int a = 0; a < input.anchors.size(); ++a) {
    os << " " << input.anchors.id(a) << " (";
    for (int k = 0; k < args.dimension; ++k) os << (k ? ", " : "") << result.anchor_std(k, a);
    os << ")";
  }
  os << "\n";
  std::cerr << os.str();
  return kOk;
}

}  // namespace

void register_survey(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("survey", "Estimate anchor positions (and the tag path) from ranges alone");
  auto args = std::make_shared<SurveyArgs>();
  cmd->add_option("--ranges", args->ranges,
                  "Ranges CSV: t,epoch,anchor_id,tag_id,range (ground truth ignored; default: standard input)");
  cmd->add_option("--dimension", args->dimension, "2: anchors and tags in horizontal planes (default); 3: free")
      ->check(CLI::IsMember({2, 3}));
  auto* za = cmd->add_option("--anchor-height", args->anchor_height, "Planar: anchors' height ZA (output z)");
  cmd->add_option("--tag-height", args->tag_height, "Planar: tags' height ZT (default ZA)")->needs(za);
  cmd->add_option("--prior", args->prior, "Approximate anchors CSV: seeds the solve; the output is in its frame");
  cmd->add_option("--anchor-ranges", args->anchor_ranges, "Anchor-to-anchor ranges CSV anchor_a,anchor_b,range");
  cmd->add_option("--out", args->out, "Write the anchors CSV here (default: standard output)");
  cmd->add_option("--summary", args->summary, "Write the summary as JSON to this file");
  cmd->add_option("--loss", args->loss, "Robust loss: huber (default) or cauchy")->check(CLI::IsMember({"huber", "cauchy"}));
  cmd->add_option("--loss-scale", args->loss_scale, "Robust loss scale (m)")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--epochs", args->epochs, "Only epochs FROM:TO (TO excluded)");
  cmd->add_option("--time", args->times, "Only epochs whose t is in FROM:TO");
  cmd->add_flag("--skip-bad", args->skip_bad, "Skip bad rows with a warning instead of stopping");
  cmd->callback([&action, args] { action = [args] { return run_survey(*args); }; });
}

}  // namespace dcoupling::cli
