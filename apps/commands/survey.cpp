// `dcoupling survey`: anchor positions (and the tag path) from ranges alone.
#include <unistd.h>

#include <iostream>
#include <optional>

#include "command.hpp"
#include "dcoupling/io/detail/localization_json.hpp"
#include "dcoupling/io/localization_survey.hpp"
#include "dcoupling/io/output_files.hpp"
#include "number_checks.hpp"
#include "../survey/survey_solver.hpp"

namespace dcoupling::cli {
namespace {

struct SurveyArgs {
  std::string ranges = "-", prior, anchor_ranges, out, summary, loss = "huber", solver = "schur", epochs,
              times;
  int dimension = 2;
  std::optional<double> anchor_height, tag_height;
  double loss_scale = SurveyOptions{}.loss_scale;
  bool skip_bad = false;
};

void warn(const std::string& message) { std::cerr << "warning: " << message << "\n"; }

int run_survey(const SurveyArgs& args) {
  io::SurveySettings settings;
  settings.dimension = args.dimension;
  settings.anchor_height = args.anchor_height;
  settings.tag_height = args.tag_height;
  settings.loss = args.loss;
  settings.loss_scale = args.loss_scale;
  settings.solver = args.solver;
  settings.prior_name = args.prior;
  if (!args.epochs.empty()) io::EpochWindow::parse_epochs(args.epochs, settings.window);
  if (!args.times.empty()) io::EpochWindow::parse_times(args.times, settings.window);
  std::optional<io::AnchorTable> prior;
  if (!args.prior.empty()) prior = io::read_anchors_csv(args.prior);
  io::FileSource source(args.ranges);
  settings.ranges_name = source.name();
  io::CsvScanner scanner(source, source.name());
  io::BadRowPolicy policy(args.skip_bad, warn);
  // Opened now (a missing file is reported before the ranges are read), read once the ranges
  // have named the anchors.
  std::optional<io::FileSource> anchor_ranges_file;
  io::AnchorRangesReader anchor_ranges;
  if (!args.anchor_ranges.empty()) {
    anchor_ranges_file.emplace(args.anchor_ranges);
    anchor_ranges = [&](const io::IdIndex& anchors) {
      return io::parse_anchor_ranges_csv(*anchor_ranges_file, args.anchor_ranges, anchors);
    };
  }
  io::SurveyInput input;
  io::prepare_survey(settings, scanner, prior ? &*prior : nullptr, anchor_ranges, policy, input,
                     cli_spelling);

  const SurveyOptions options = io::survey_options(settings);
  SurveyResult result;
  try {
    result = solve_survey(input.problem, options);
  } catch (const InvalidInput& e) {
    throw io::survey_error(e, input, source.name(), cli_spelling);
  }
  const std::optional<double> z = args.dimension == 2 ? args.anchor_height : std::nullopt;
  const std::string csv = io::format_anchors_csv(input.anchors, result.anchors, z);
  if (args.out.empty()) {
    io::FdSink out(STDOUT_FILENO, "<stdout>");
    out.write(csv);
  } else {
    io::write_file_atomically(args.out, csv);
  }
  if (!args.summary.empty())
    io::write_file_atomically(args.summary,
                              io::survey_summary(settings, input, result, prior.has_value()).dump(2) + "\n");
  std::cerr << io::format_survey_summary(settings, input, result, options, prior.has_value());
  return kOk;
}

}  // namespace

void register_survey(CLI::App* cmd, Action& action) {
  auto args = std::make_shared<SurveyArgs>();
  cmd->add_option(
      "--ranges", args->ranges,
      "Ranges CSV: t,epoch,anchor_id,tag_id,range (ground truth ignored; default: standard input)");
  cmd->add_option("--dimension", args->dimension,
                  "2: anchors and tags in horizontal planes (default); 3: free")
      ->check(CLI::IsMember({2, 3}));
  auto* za = cmd->add_option("--anchor-height", args->anchor_height, "Planar: anchors' height ZA (output z)");
  cmd->add_option("--tag-height", args->tag_height, "Planar: tags' height ZT (default ZA)")->needs(za);
  cmd->add_option("--prior", args->prior,
                  "Approximate anchors CSV: seeds the solve; the output is in its frame");
  cmd->add_option("--anchor-ranges", args->anchor_ranges,
                  "Anchor-to-anchor ranges CSV anchor_a,anchor_b,range");
  cmd->add_option("--out", args->out, "Write the anchors CSV here (default: standard output)");
  cmd->add_option("--summary", args->summary, "Write the summary as JSON to this file");
  cmd->add_option("--loss", args->loss, "Robust loss: huber (default) or cauchy")
      ->check(CLI::IsMember({"huber", "cauchy"}));
  cmd->add_option("--solver", args->solver,
                  "Least-squares solver: schur (default: the survey's own Levenberg-Marquardt, positions "
                  "eliminated one at a time, memory O(anchors + positions)) or ceres (Ceres Solver's, in "
                  "a build with Ceres)")
      ->check(CLI::IsMember({"schur", "ceres"}));
  cmd->add_option("--loss-scale", args->loss_scale, "Robust loss scale (m)")
      ->capture_default_str()
      ->check(positive_number());
  cmd->add_option("--epochs", args->epochs, "Only epochs FROM:TO (TO excluded)");
  cmd->add_option("--time", args->times, "Only epochs whose t is in FROM:TO");
  cmd->add_flag("--skip-bad", args->skip_bad, "Skip bad rows with a warning instead of stopping");
  cmd->callback([&action, args] { action = [args] { return run_survey(*args); }; });
}

}  // namespace dcoupling::cli
