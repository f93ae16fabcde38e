// `dcoupling sweep SCENARIO.yaml --rotations FROM:TO:STEP --trials N [--perturbations FROM:TO:STEP]
//  [--threads T] [--out DIR]`: region of attraction by seeded trials.
#include <unistd.h>

#include <charconv>
#include <iostream>

#include "command.hpp"
#include "dcoupling/analysis/parallel.hpp"
#include "dcoupling/analysis/sweep.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/io/scenario.hpp"
#include "dcoupling/plot/gnuplot.hpp"
#include "sweep_support.hpp"

namespace dcoupling::cli {

std::vector<double> parse_range(const std::string& text, const std::string& option) {
  std::vector<double> parts;
  std::size_t begin = 0;
  for (;;) {
    const std::size_t colon = text.find(':', begin);
    const std::string piece = text.substr(begin, colon == std::string::npos ? std::string::npos : colon - begin);
    double v = 0;
    const auto [ptr, ec] = std::from_chars(piece.data(), piece.data() + piece.size(), v);
    if (piece.empty() || ec != std::errc() || ptr != piece.data() + piece.size())
      throw std::invalid_argument(option + ": expected FROM:TO:STEP numbers, got '" + text + "'");
    parts.push_back(v);
    if (colon == std::string::npos) break;
    begin = colon + 1;
  }
  if (parts.size() != 3) throw std::invalid_argument(option + ": expected FROM:TO:STEP, got '" + text + "'");
  try {
    return inclusive_range(parts[0], parts[1], parts[2]);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(option + ": " + e.what());
  }
}

std::function<void(std::size_t, std::size_t)> terminal_progress(const char* label) {
  if (!::isatty(STDERR_FILENO)) return {};
  return [label](std::size_t done, std::size_t total) {
    const std::size_t step = std::max<std::size_t>(1, total / 200);
    if (done % step != 0 && done != total) return;
    const int width = 40;
    const int filled = static_cast<int>(width * done / total);
    std::cerr << "\r" << label << " [" << std::string(filled, '#') << std::string(width - filled, '.') << "] " << done
              << "/" << total << (done == total ? "\n" : "") << std::flush;
  };
}

std::string roa_csv(const std::vector<SweepCell>& cells, bool rotations, bool perturbations) {
  std::string csv;
  if (rotations) csv += "rotation_deg,";
  if (perturbations) csv += "perturbation,";
  csv += "trials,converged,diverged,undecided,diverged_fraction,predicted_stable\n";
  for (const auto& c : cells) {
    if (rotations) io::append_number(csv, c.point.rotation_deg), csv += ',';
    if (perturbations) io::append_number(csv, c.point.perturbation), csv += ',';
    csv += std::to_string(c.trials) + "," + std::to_string(c.converged) + "," + std::to_string(c.diverged) + "," +
           std::to_string(c.undecided) + ",";
    io::append_number(csv, c.diverged_fraction());
    csv += c.predicted_stable ? ",1\n" : ",0\n";
  }
  return csv;
}

plot::Figure roa_figure(const std::string& name, const std::string& data_file, const std::string& title, bool rotations) {
  plot::Figure f;
  f.name = name;
  f.title = title;
  f.xlabel = rotations ? "rotation theta (degrees)" : "start perturbation eps";
  f.ylabel = "diverged fraction";
  f.preamble = {"set yrange [-0.02:1.05]"};
  if (rotations) {
    f.preamble.push_back("set xtics 90");
    f.series.push_back({data_file, "1:(1-column('predicted_stable'))", "predicted unstable (C R^T not Hurwitz)",
                        "filledcurves y1=0 fs transparent solid 0.25 noborder lc rgb '#d62728'", ""});
  }
  f.series.push_back({data_file, "1:(column('diverged_fraction'))", "diverged fraction (simulated)",
                      "linespoints pt 7 ps 0.5 lw 2 lc rgb '#1f77b4'", ""});
  return f;
}

namespace {

struct SweepArgs {
  std::string scenario, rotations, perturbations, out;
  int trials = 100;
  int threads = 0;
};

int run_sweep_command(const SweepArgs& args) {
  const io::Scenario scenario = io::load_scenario(args.scenario);
  SweepSpec spec;
  if (!args.rotations.empty()) spec.rotations_deg = parse_range(args.rotations, "--rotations");
  if (!args.perturbations.empty()) spec.perturbations = parse_range(args.perturbations, "--perturbations");
  if (spec.rotations_deg.empty() && spec.perturbations.empty())
    throw std::invalid_argument("sweep: expected --rotations and/or --perturbations");
  spec.trials = args.trials;
  spec.threads = args.threads > 0 ? args.threads : hardware_threads();
  spec.seed = scenario.seed;
  const ScenarioSweep sweep = make_scenario_sweep(scenario, !spec.rotations_deg.empty(), !spec.perturbations.empty());
  const auto cells = run_sweep(spec, sweep.trial, sweep.predicted, terminal_progress("sweep"));

  const bool rotations = !spec.rotations_deg.empty(), perturbations = !spec.perturbations.empty();
  const std::string out_dir = args.out.empty() ? "out/" + std::filesystem::path(args.scenario).stem().string() + "-sweep" : args.out;
  {
    io::StagedOutput out(out_dir);
    out.write("roa.csv", roa_csv(cells, rotations, perturbations));
    out.commit();
  }
  std::string error;
  if (rotations != perturbations) {
    const auto figure = roa_figure("roa", "roa.csv",
                                   sweep.label + ": " + std::to_string(spec.trials) + " trials per point", rotations);
    if (!plot::render(figure, out_dir, &error)) std::cerr << "warning: " << error << "\n";
  }
  int diverged = 0, total = 0;
  for (const auto& c : cells) diverged += c.diverged, total += c.trials;
  std::cout << "sweep: " << cells.size() << " points x " << spec.trials << " trials, " << diverged << "/" << total
            << " diverged; wrote " << out_dir << "/roa.csv\n";
  return kOk;
}

}  // namespace

void register_sweep(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("sweep", "Region of attraction: seeded trials over rotation angles and/or perturbations");
  auto args = std::make_shared<SweepArgs>();
  cmd->add_option("scenario", args->scenario, "Scenario file (YAML)")->required();
  cmd->add_option("--rotations", args->rotations, "Angles in degrees FROM:TO:STEP (homing: anchors; formation: start)");
  cmd->add_option("--perturbations", args->perturbations, "Start perturbation sizes FROM:TO:STEP");
  cmd->add_option("--trials", args->trials, "Trials per grid point")->check(CLI::Range(1, 10'000'000));
  cmd->add_option("--threads", args->threads, "Worker threads (default: all cores)")->check(CLI::Range(0, 4096));
  cmd->add_option("--out", args->out, "Output folder (default out/<scenario>-sweep)");
  cmd->callback([&action, args] { action = [args] { return run_sweep_command(*args); }; });
}

}  // namespace dcoupling::cli
