// `dcoupling reproduce [--out DIR] [--quick] [--threads T]`: every experiment of the paper, in
// one process or with its region-of-attraction sweeps spread over the ranks of an MPI job.
#include <charconv>
#include <chrono>
#include <exception>
#include <iostream>
#include <memory>
#include <optional>

#include "command.hpp"
#include "console.hpp"
#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/experiments/reproduce.hpp"
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/plot/html_view.hpp"
#include "dcoupling/studies/parallel.hpp"
#include "number_checks.hpp"
#include "sweep_ranks.hpp"

namespace dcoupling::cli {
namespace {

struct ReproduceArgs {
  std::string out = "out/reproduce";
  bool quick = false;
  int threads = 0;
  std::string seed = "1";
  std::string figures = "all";
  bool wait = false;
};

// A seed is a non-negative integer that fits 64 bits: "-1" or 2^64 are refused, not wrapped.
std::uint64_t parse_seed(const std::string& text) {
  std::uint64_t value = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || text[0] == '-' || text[0] == '+' || ec != std::errc() ||
      ptr != text.data() + text.size())
    throw InvalidInput("--seed", "an integer from 0 to 18446744073709551615", "'" + text + "'");
  return value;
}

experiments::ReproduceOptions reproduce_options(const ReproduceArgs& args, int threads) {
  experiments::ReproduceOptions options;
  options.out_dir = args.out;
  options.quick = args.quick;
  options.threads = threads;
  options.seed = parse_seed(args.seed);
  options.figures = plot::FigureFormats::parse(args.figures);
  return options;
}

// `start`: when the work began (under MPI, before the distributed sweeps).
int reproduce_with(const ReproduceArgs& args, experiments::ReproduceOptions options,
                   std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now()) {
  io::OutputFolder folder(args.out, args.wait);  // every experiment's files and the report: one transaction
  std::cout << "reproducing the paper's experiments" << (args.quick ? " (quick)" : "") << " into " << args.out
            << "\n";
  std::vector<experiments::ExperimentResult> results;
  {
    // Always longer than a couple of seconds: the line shows from the start (on a terminal).
    ProgressLine line("reproduce");
    AboveProgress log(std::cout, line);
    if (line.enabled())
      options.progress = [&line](std::size_t done, std::size_t total) { line.update(done, total); };
    results = experiments::reproduce_all(options, log.stream());
  }
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  experiments::write_report(results, options, elapsed);
  // report.html: the same report with every experiment's interactive page linked (plot/html_view).
  // It reads the new experiments' files where they are staged and joins their commit: a kill
  // never leaves the previous run's pages beside the new data.
  for (const auto& page : plot::write_report_pages(folder.staging()))
    folder.add(page.lexically_relative(folder.staging()));
  folder.commit();
  int agreeing = 0;
  for (const auto& r : results) agreeing += r.agrees;
  std::cout << agreeing << "/" << results.size() << " experiments agree with the paper; " << elapsed
            << " s; report: " << args.out << "/report.md, " << args.out << "/report.html\n";
  return kOk;
}

// mpirun/srun: every rank runs its share of the region-of-attraction sweeps (the grids and
// trials of experiments::reproduce_sweeps, handed out as `sweep` does); rank 0 then runs the
// experiments with those cells and alone writes the outputs.
int reproduce_on_cluster(const ReproduceArgs& args) {
  const auto start = std::chrono::steady_clock::now();
  const auto cluster = join_cluster();
  const int threads = args.threads > 0 ? args.threads : default_rank_threads(*cluster);
  std::optional<experiments::ReproduceOptions> options;
  const auto input = share_sweep_input(*cluster, [&] {
    options.emplace(reproduce_options(args, threads));
    return SweepInput{};
  });
  if (!input) return kOk;  // rank 0 reported the bad input and exits 2 for the job
  if (!options) options.emplace(reproduce_options(args, threads));
  const auto sweeps_owner = std::make_shared<const std::vector<experiments::ReproduceSweep>>(
      experiments::reproduce_sweeps(*options));
  const std::vector<experiments::ReproduceSweep>& sweeps = *sweeps_owner;
  std::vector<std::vector<SweepCell>> cells(sweeps.size());
  for (std::size_t i = 0; i < sweeps.size(); ++i) {
    const SweepLayout layout(sweeps[i].grid, sweeps[i].spec.trials, {});
    std::exception_ptr error;
    try {
      auto result =
          run_sweep_on_ranks(*cluster, layout, sweeps[i].spec.seed, sweeps[i].trial, threads, {}, {});
      if (result) cells[i] = std::move(*result);
    } catch (...) {
      error = std::current_exception();  // rank 0: a rank failed; it reports once
    }
    // Collective after every sweep: no message of sweep i is still in flight when a rank
    // starts sweep i + 1 (messages carry no sweep number), and every rank learns whether
    // rank 0 goes on, so a failure ends the job instead of leaving workers waiting.
    if (cluster->broadcast(cluster->rank() == 0 ? std::string(error ? "0" : "1") : std::string()) != "1") {
      if (error) std::rethrow_exception(error);
      return kOk;  // rank 0 reports the failure and its exit code is the job's
    }
  }
  if (cluster->rank() != 0) return kOk;
  options->sweep_runner = [&cells](std::size_t index, const experiments::ReproduceSweep&) {
    return cells[index];
  };
  options->sweeps = sweeps_owner;  // built once on this rank, for its trials and the experiment
  return reproduce_with(args, std::move(*options), start);
}

int run_reproduce(const ReproduceArgs& args) {
  const int rank = launcher_rank();
  if (rank >= 0 && mpi_built()) return reproduce_on_cluster(args);
  if (rank > 0) return kOk;  // built without MPI: rank 0 runs everything alone
  if (rank == 0) std::cerr << "warning: built without MPI; rank 0 runs the whole reproduction\n";
  return reproduce_with(args, reproduce_options(args, args.threads > 0 ? args.threads : hardware_threads()));
}

}  // namespace

void register_reproduce(CLI::App* cmd, Action& action) {
  auto args = std::make_shared<ReproduceArgs>();
  cmd->add_option("--out", args->out, "Output folder (default out/reproduce); existing files are replaced");
  cmd->add_flag("--quick", args->quick, "Fewer trials in the statistical experiments (well under a minute)");
  cmd->add_option("--threads", args->threads, "Worker threads (default: all cores)")
      ->check(whole_number_in(0, 4096));
  cmd->add_option("--seed", args->seed, "Base seed of every random draw (integer >= 0)")
      ->capture_default_str();
  add_figures_option(cmd, args->figures);
  add_wait_flag(cmd, args->wait);
  cmd->callback([&action, args] { action = [args] { return run_reproduce(*args); }; });
}

}  // namespace dcoupling::cli
