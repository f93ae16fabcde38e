// `dcoupling reproduce [--out DIR] [--quick] [--threads T]`: every experiment of the paper.
#include <charconv>
#include <chrono>
#include <iostream>

#include "command.hpp"
#include "console.hpp"
#include "dcoupling/analysis/parallel.hpp"
#include "dcoupling/experiments/reproduce.hpp"

namespace dcoupling::cli {
namespace {

struct ReproduceArgs {
  std::string out = "out/reproduce";
  bool quick = false;
  int threads = 0;
  std::string seed = "1";
  std::string figures = "all";
};

// A seed is a non-negative integer that fits 64 bits: "-1" or 2^64 are refused, not wrapped.
std::uint64_t parse_seed(const std::string& text) {
  std::uint64_t value = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || text[0] == '-' || text[0] == '+' || ec != std::errc() || ptr != text.data() + text.size())
    throw std::invalid_argument("--seed: expected an integer from 0 to 18446744073709551615, got '" + text + "'");
  return value;
}

int run_reproduce(const ReproduceArgs& args) {
  experiments::ReproduceOptions options;
  options.out_dir = args.out;
  options.quick = args.quick;
  options.threads = args.threads > 0 ? args.threads : hardware_threads();
  options.seed = parse_seed(args.seed);
  options.figures = plot::FigureFormats::parse(args.figures);
  std::cout << "reproducing the paper's experiments" << (args.quick ? " (quick)" : "") << " into " << args.out << "\n";
  const auto start = std::chrono::steady_clock::now();
  std::vector<experiments::ExperimentResult> results;
  {
    // Always longer than a couple of seconds: the line shows from the start (on a terminal).
    ProgressLine line("reproduce");
    AboveProgress log(std::cout, line);
    if (line.enabled()) options.progress = [&line](std::size_t done, std::size_t total) { line.update(done, total); };
    results = experiments::reproduce_all(options, log.stream());
  }
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  experiments::write_report(results, options, elapsed);
  int agreeing = 0;
  for (const auto& r : results) agreeing += r.agrees;
  std::cout << agreeing << "/" << results.size() << " experiments agree with the paper; " << elapsed
            << " s; report: " << args.out << "/report.md\n";
  return kOk;
}

}  // namespace

void register_reproduce(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("reproduce", "Rerun every experiment of the paper: figures, report.md, report.json");
  auto args = std::make_shared<ReproduceArgs>();
  cmd->add_option("--out", args->out, "Output folder (default out/reproduce); existing files are replaced");
  cmd->add_flag("--quick", args->quick, "Fewer trials in the statistical experiments (well under a minute)");
  cmd->add_option("--threads", args->threads, "Worker threads (default: all cores)")->check(CLI::Range(0, 4096));
  cmd->add_option("--seed", args->seed, "Base seed of every random draw (integer >= 0)")->capture_default_str();
  add_figures_option(cmd, args->figures);
  cmd->callback([&action, args] { action = [args] { return run_reproduce(*args); }; });
}

}  // namespace dcoupling::cli
