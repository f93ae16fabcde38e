// `dcoupling sweep SCENARIO.yaml [--rotations FROM:TO:STEP] [--perturbations FROM:TO:STEP]
//  [--vary KEY=FROM:TO:STEP]... --trials N [--threads T] [--out DIR] [--checkpoint FILE]`:
//  region of attraction by seeded trials, on one process or on the ranks of an MPI job
//  (mpirun/srun).
#include <unistd.h>

#include <array>
#include <charconv>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>

#include "command.hpp"
#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/io/input_error.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/io/roa_output.hpp"
#include "dcoupling/io/sweep_checkpoint.hpp"
#include "dcoupling/plot/gnuplot.hpp"
#include "dcoupling/scenario/scenario.hpp"
#include "dcoupling/scenario/scenario_override.hpp"
#include "dcoupling/scenario/yaml_reader.hpp"
#include "dcoupling/studies/parallel.hpp"
#include "dcoupling/studies/sweep.hpp"
#include "dcoupling/studies/sweep_schedule.hpp"
#include "dcoupling/version.hpp"  // the version enters sweep checkpoints' fingerprints
#include "number_checks.hpp"
#include "sweep_ranks.hpp"
#include "sweep_support.hpp"

namespace dcoupling::cli {

namespace {

// Why sweep refuses agents[].waypoints and formation_schedule.
constexpr const char* kSweepRefusesSchedules =
    "a sweep's region of attraction is about one fixed equilibrium (run the schedule with `dcoupling run`, "
    "or sweep each target as its own scenario)";

// FROM:TO:STEP as three numbers.
std::array<double, 3> parse_range_numbers(const std::string& text, const std::string& option) {
  std::vector<double> parts;
  std::size_t begin = 0;
  for (;;) {
    const std::size_t colon = text.find(':', begin);
    const std::string piece =
        text.substr(begin, colon == std::string::npos ? std::string::npos : colon - begin);
    double v = 0;
    const auto [ptr, ec] = std::from_chars(piece.data(), piece.data() + piece.size(), v);
    if (piece.empty() || ec != std::errc() || ptr != piece.data() + piece.size())
      throw InvalidInput(option, "FROM:TO:STEP numbers", "'" + text + "'");
    parts.push_back(v);
    if (colon == std::string::npos) break;
    begin = colon + 1;
  }
  if (parts.size() != 3) throw InvalidInput(option, "FROM:TO:STEP", "'" + text + "'");
  return {parts[0], parts[1], parts[2]};
}

// The numbers as the user wrote them, not as to_string prints them.
InvalidInput range_error(const std::string& text, const std::string& option) {
  return InvalidInput(
      option, "finite FROM:TO:STEP with a nonzero STEP going from FROM towards TO, at most 1e6 values",
      "'" + text + "'");
}

}  // namespace

std::vector<double> parse_range(const std::string& text, const std::string& option) {
  const auto [from, to, step] = parse_range_numbers(text, option);
  try {
    return inclusive_range(from, to, step);
  } catch (const std::invalid_argument&) {
    throw range_error(text, option);
  }
}

SweepKeyAxis parse_vary(const std::string& text) {
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InvalidInput("--vary", "KEY=FROM:TO:STEP (e.g. noise.magnitude=0:0.2:0.05)", "'" + text + "'");
  const std::string key = text.substr(0, eq), range = text.substr(eq + 1);
  try {
    (void)scenario::parse_key_path(key);
  } catch (const InvalidInput& e) {
    throw e.renamed("--vary");
  }
  const auto [from, to, step] = parse_range_numbers(range, "--vary " + key);
  try {
    return scenario::key_axis(key, from, to,
                              step);  // the one rounding of swept values (scenario/scenario_sweep.hpp)
  } catch (const std::invalid_argument&) {
    throw range_error(range, "--vary " + key);
  }
}

plot::Figure roa_figure(const std::string& name, const std::string& data_file, const std::string& title,
                        bool rotations) {
  return roa_figure(name, data_file, title, rotations ? "rotation theta (degrees)" : "start perturbation eps",
                    rotations);
}

plot::Figure roa_figure(const std::string& name, const std::string& data_file, const std::string& title,
                        const std::string& xlabel, bool degrees) {
  plot::Figure f;
  f.name = name;
  f.title = title;
  f.xlabel = xlabel;
  f.ylabel = "diverged fraction";
  f.preamble = {"set yrange [-0.02:1.05]"};
  if (degrees) f.preamble.push_back("set xtics 90");
  // One box per grid point (adjacent boxes touch), shaded from the prediction column.
  f.series.push_back({data_file, "1:(strcol('prediction') eq 'unstable' ? 1.05 : 0)", "predicted unstable",
                      "boxes fs transparent solid 0.25 noborder lc rgb '#d62728'", ""});
  f.series.push_back({data_file, "1:(strcol('prediction') eq 'marginal' ? 1.05 : 0)", "predicted marginal",
                      "boxes fs transparent solid 0.25 noborder lc rgb '#ff7f0e'", ""});
  f.series.push_back({data_file, "1:(column('diverged_fraction'))", "diverged fraction (simulated)",
                      "linespoints pt 7 ps 0.5 lw 2 lc rgb '#1f77b4'", ""});
  return f;
}

namespace {

struct SweepArgs {
  std::string scenario, rotations, perturbations, out, checkpoint, figures = "all";
  std::vector<std::string> vary;  ///< KEY=FROM:TO:STEP, in order
  int trials = 100;
  int threads = 0;
  bool wait = false;
  bool rank_stats = false;
};

std::string sweep_out_dir(const SweepArgs& args) {
  return args.out.empty() ? "out/" + scenario_stem(args.scenario) + "-sweep" : args.out;
}

// Everything that decides the counts: the command line and the scenario file's bytes.
struct SweepSetup {
  SweepSpec spec;
  ScenarioSweep sweep;
  std::vector<SweepCell> cells;  ///< the grid with its predictions, no outcomes yet
  bool rotations = false, perturbations = false;
  std::vector<SweepAxis> axes;  ///< in roa.csv's order
};

std::string read_scenario_bytes(const std::string& path) {
  if (path == "-") {  // standard input
    std::ostringstream buffer;
    buffer << std::cin.rdbuf();
    return buffer.str();
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw io::InputError({path, 0, 0}, "", "cannot open the file for reading");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

SweepSetup setup_sweep(const SweepArgs& args, const std::string& scenario_text, int threads) {
  const std::string name = args.scenario == "-" ? "<stdin>" : args.scenario;
  const scenario::YamlValue root = scenario::load_yaml_text(scenario_text, name);
  const scenario::Scenario scenario = scenario::parse_scenario(root);
  scenario::refuse_time_varying_targets(root, kSweepRefusesSchedules);
  SweepSetup setup;
  SweepSpec& spec = setup.spec;
  if (!args.rotations.empty()) spec.rotations_deg = parse_range(args.rotations, "--rotations");
  if (!args.perturbations.empty()) spec.perturbations = parse_range(args.perturbations, "--perturbations");
  for (double eps : spec.perturbations)
    if (eps < 0)
      throw InvalidInput("--perturbations", "sizes >= 0 (as start.perturbation)",
                         "'" + args.perturbations + "'");
  for (const std::string& v : args.vary) spec.keys.push_back(parse_vary(v));
  if (spec.rotations_deg.empty() && spec.perturbations.empty() && spec.keys.empty())
    throw InvalidInput("sweep", "--rotations, --perturbations and/or --vary KEY=FROM:TO:STEP");
  spec.trials = args.trials;
  spec.threads = threads;
  spec.seed = scenario.seed;
  setup.axes = sweep_axes(spec);
  setup.sweep = spec.keys.empty()
                    ? make_scenario_sweep(scenario, !spec.rotations_deg.empty(), !spec.perturbations.empty())
                    : make_scenario_sweep(scenario_text, name, spec);
  setup.rotations = !spec.rotations_deg.empty();
  setup.perturbations = !spec.perturbations.empty();
  setup.cells = sweep_grid(spec, setup.sweep.predicted);
  return setup;
}

std::unique_ptr<io::SweepCheckpoint> open_checkpoint(const SweepArgs& args, const SweepSetup& setup,
                                                     const std::string& scenario_text) {
  if (args.checkpoint.empty()) return nullptr;
  const SweepSpec& spec = setup.spec;
  const io::SweepIdentity identity{scenario_text,      spec.seed,           spec.trials,
                                   setup.rotations,    setup.perturbations, spec.rotations_deg,
                                   spec.perturbations, dcoupling::version_string,   spec.keys};
  return std::make_unique<io::SweepCheckpoint>(args.checkpoint, io::sweep_fingerprint(identity),
                                               setup.cells.size(), spec.trials);
}

std::function<void(std::size_t, const SweepCell&)> append_to(io::SweepCheckpoint* checkpoint) {
  if (!checkpoint) return {};
  return [checkpoint](std::size_t index, const SweepCell& cell) { checkpoint->append(index, cell); };
}

// `folder`: the output folder locked before the trials ran (nullptr: lock it now).
int write_sweep_outputs(const SweepArgs& args, const SweepSetup& setup, const std::vector<SweepCell>& cells,
                        const io::SweepCheckpoint* checkpoint, io::OutputFolder* folder = nullptr) {
  const SweepSpec& spec = setup.spec;
  const bool rotations = setup.rotations, perturbations = setup.perturbations;
  const std::string out_dir = sweep_out_dir(args);
  std::optional<io::OutputFolder> own;
  if (!folder) folder = &own.emplace(out_dir, args.wait);
  {
    io::StagedOutput out(out_dir);
    out.write("roa.csv",
              spec.keys.empty() ? io::roa_csv(cells, rotations, perturbations) : io::roa_csv(cells, spec));
    out.commit();
  }
  plot::Renderer renderer(plot::FigureFormats::parse(args.figures));
  if (setup.axes.size() == 1) {  // two axes: the table only
    const SweepAxis& axis = setup.axes.front();
    const std::string title = setup.sweep.label + ": " + std::to_string(spec.trials) + " trials per point";
    const auto figure = axis.kind == SweepAxis::Kind::key
                            ? roa_figure("roa", "roa.csv", title, spec.keys[axis.key].key, false)
                            : roa_figure("roa", "roa.csv", title, rotations);
    renderer.render(figure, out_dir);
  }
  folder->commit();
  int diverged = 0, total = 0, recorded = 0, deadlocked = 0, collided = 0;
  for (const auto& c : cells)
    diverged += c.diverged, total += c.trials, recorded += c.safety_trials, deadlocked += c.deadlock_trials,
        collided += c.collision_trials;
  if (checkpoint)
    std::cout << "checkpoint: " << checkpoint->done_count() << " of " << cells.size()
              << " points were done before this run (" << checkpoint->path().string() << ")\n";
  std::cout << "sweep: " << cells.size() << " points x " << spec.trials << " trials, " << diverged << "/"
            << total << " diverged";
  if (recorded > 0)
    std::cout << ", " << deadlocked << "/" << recorded << " deadlocked, " << collided << "/" << recorded
              << " with a collision";
  std::cout << "; wrote " << out_dir << "/roa.csv\n";
  return kOk;
}

// mpirun/srun: rank 0 validates and writes; every rank runs trials (sweep_ranks.hpp).
int run_sweep_on_cluster(const SweepArgs& args) {
  const auto cluster = join_cluster();
  if (const char* tasks = std::getenv("SLURM_NTASKS"); tasks && cluster->size() == 1 && std::atoi(tasks) > 1)
    std::cerr << "warning: Slurm started " << tasks
              << " tasks but MPI sees one rank (srun needs --mpi=pmix): "
              << "each task runs the whole sweep\n";
  const int threads = args.threads > 0 ? args.threads : default_rank_threads(*cluster);
  std::optional<SweepSetup> setup;
  std::unique_ptr<io::SweepCheckpoint> checkpoint;
  const auto input = share_sweep_input(*cluster, [&] {
    SweepInput in;
    in.scenario_text = read_scenario_bytes(args.scenario);
    setup.emplace(setup_sweep(args, in.scenario_text, threads));
    checkpoint = open_checkpoint(args, *setup, in.scenario_text);
    if (checkpoint) in.done = checkpoint->done();
    return in;
  });
  if (!input) return kOk;  // rank 0 reported the bad input and exits 2 for the job
  if (!setup) setup.emplace(setup_sweep(args, input->scenario_text, threads));
  std::vector<SweepCell> cells = setup->cells;
  if (checkpoint) checkpoint->fill(cells);
  const SweepLayout layout(std::move(cells), setup->spec.trials, input->done);
  const auto result = run_sweep_on_ranks(*cluster, layout, setup->spec.seed, setup->sweep.trial, threads,
                                         append_to(checkpoint.get()), terminal_progress("sweep"), args.rank_stats);
  if (!result) return kOk;
  return write_sweep_outputs(args, *setup, *result, checkpoint.get());
}

int run_sweep_command(const SweepArgs& args) {
  const int rank = launcher_rank();
  if (rank >= 0 && mpi_built()) return run_sweep_on_cluster(args);
  if (rank > 0) return kOk;  // built without MPI: rank 0 runs the whole sweep alone
  if (rank == 0) std::cerr << "warning: built without MPI; rank 0 runs the whole sweep\n";
  if (const char* tasks = std::getenv("SLURM_NTASKS");
      tasks && rank < 0 && std::getenv("SLURM_PROCID") && std::atoi(tasks) > 1)
    std::cerr << "warning: Slurm started " << tasks
              << " tasks without an MPI environment (srun needs --mpi=pmix): "
              << "each task runs the whole sweep\n";
  const std::string text = read_scenario_bytes(args.scenario);
  const SweepSetup setup = setup_sweep(args, text, args.threads > 0 ? args.threads : hardware_threads());
  io::OutputFolder folder(sweep_out_dir(args), args.wait);  // locked before the trials run
  const auto checkpoint = open_checkpoint(args, setup, text);
  std::vector<SweepCell> cells = setup.cells;
  if (checkpoint) checkpoint->fill(cells);
  cells =
      run_scheduled_sweep(setup.spec, std::move(cells), checkpoint ? checkpoint->done() : std::vector<bool>{},
                          setup.sweep.trial, append_to(checkpoint.get()), terminal_progress("sweep"));
  return write_sweep_outputs(args, setup, cells, checkpoint.get(), &folder);
}

}  // namespace

void register_sweep(CLI::App* cmd, Action& action) {
  auto args = std::make_shared<SweepArgs>();
  cmd->add_option("scenario", args->scenario, "Scenario file (YAML; - reads standard input)")->required();
  cmd->add_option(
      "--rotations", args->rotations,
      "Angles in degrees FROM:TO:STEP, applied on top of the scenario's own rotation (homing: the "
      "anchor_error map T becomes R T, translation kept; formation: start.rotation R0 becomes R R0)");
  cmd->add_option(
      "--perturbations", args->perturbations,
      "Start perturbation sizes FROM:TO:STEP (the scenario's rotation is kept and predicted with)");
  cmd->add_option(
         "--vary", args->vary,
         "KEY=FROM:TO:STEP: any numeric scenario key by its path (noise.magnitude, controller.gain, "
         "agents[0].start[1], ...), set in the file per value and the scenario read again; repeat for two "
         "axes (at most two axes with --rotations/--perturbations)")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  cmd->footer(
      "roa.csv's last column `prediction` is the verdict (stable | marginal | unstable) of the law that is "
      "run,\n"
      "linearised at the trial's equilibrium; predicted_stable is 1 only for stable. The figure shades it.");
  cmd->add_option("--trials", args->trials, "Trials per grid point")
      ->check(whole_number_in(1, 10'000'000))
      ->capture_default_str();
  cmd->add_option("--threads", args->threads, "Worker threads (default: all cores)")
      ->check(whole_number_in(0, 4096));
  cmd->add_option("--out", args->out, "Output folder (default out/<scenario>-sweep)");
  cmd->add_option("--checkpoint", args->checkpoint,
                  "Append finished grid points to FILE; a rerun of the same sweep skips them");
  cmd->add_flag("--rank-stats", args->rank_stats,
               "At the end, each rank's trials and CPU seconds on standard error (the split of the work)");
  add_figures_option(cmd, args->figures);
  add_wait_flag(cmd, args->wait);
  cmd->callback([&action, args] { action = [args] { return run_sweep_command(*args); }; });
}

}  // namespace dcoupling::cli
