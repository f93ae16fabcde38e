// Beyond the paper, experiment 9: differential-drive robots (unicycles, Robotarium-like
// limits) from random positions and headings, the distance-coupled law (eq:formation_control)
// against the gradient baseline from the same starts.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "dcoupling/analysis/formation_linearization.hpp"
#include "dcoupling/experiments/reproduce.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/plot/figures.hpp"
#include "dcoupling/scenario/formation_output.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/studies/parallel.hpp"
#include "experiment_support.hpp"
#include "field_support.hpp"

namespace dcoupling::experiments {
// Named, so that a unity batch with the other experiment files sees no clashes.
namespace field {
namespace {

// Records one shown run: trajectory.csv / metrics.csv rows and the path figure's data.
struct ShownRun : FormationObserver {
  ShownRun(int agents, const std::vector<std::string>& state_columns)
      : csv(2, false, state_columns), paths(agents, 2) {}
  void on_state_columns(double t, const Eigen::MatrixXd& columns) override {
    csv.on_state_columns(t, columns);
  }
  void on_sample(double t, const Eigen::MatrixXd& x, const Eigen::MatrixXd* e, double W) override {
    csv.on_sample(t, x, e, W);
    for (Eigen::Index k = 0; k < x.cols(); ++k) {
      const double row[2] = {x(0, k), x(1, k)};
      paths.add(static_cast<int>(k), row);
    }
  }
  scenario::FormationCsvRecorder csv;
  plot::DecimatedBlocks paths;
};

// The path figure of one law, with X_eq fitted onto the end and, when given, each robot's
// starting heading as a short arrow from its ranging point.
plot::Figure paths_figure(const std::string& name, const std::string& title, const std::string& data_file,
                          const FormationProblem& problem, const FormationResult& result, const ShownRun& run,
                          const Eigen::MatrixXd& start, const Eigen::VectorXd& headings, double arrow) {
  plot::PathFigureSpec spec;
  spec.name = name;
  spec.title = title;
  spec.data_file = data_file;
  spec.final_positions = result.final_positions;
  const auto& fit = result.alignment;
  if (fit.rotation.size())
    spec.target_outline = fit.rotation.transpose() * (problem.target().colwise() - fit.translation);
  plot::Figure f = plot::path_figure(spec, run.paths);
  if (headings.size() == 0) return f;
  std::string rows;
  for (Eigen::Index k = 0; k < start.cols(); ++k)
    rows += number(start(0, k)) + " " + number(start(1, k)) + " " + number(arrow * std::cos(headings[k])) +
            " " + number(arrow * std::sin(headings[k])) + "\n";
  f.data_blocks.push_back({"headings", rows});
  // 2-D: the last command is the plot itself.
  f.commands.back() +=
      ", \\\n       $headings using 1:2:3:4 with vectors head filled size screen 0.012,25 lw 2 "
      "lc rgb '#333333' title 'heading at t = 0'";
  return f;
}

// ---- 9: unicycles -----------------------------------------------------------------------

// Chosen here: eight robots in an irregular, mirror-asymmetric shape about 1.4 m across
// (the Robotarium's arena is 3.2 m x 2 m); agents listed around the outline, one inside.
Eigen::MatrixXd robot_formation() {
  Eigen::MatrixXd x(2, 8);
  x << -0.6, 0.0, 0.6, 0.75, 0.3, -0.15, -0.55, 0.1,  //
      -0.3, -0.45, -0.3, 0.15, 0.45, 0.5, 0.2, 0.05;
  return x;
}

// Robotarium-like starts, ranging points at least 0.2 m apart (the robots are 0.11 m wide),
// headings uniform in [-pi, pi). near: X_eq + U[-0.5, 0.5] per coordinate (each robot placed
// near its slot); arena: uniform in the arena's [-1.5, 1.5] x [-0.9, 0.9] m, unrelated to X_eq.
enum class StartFamily { near, arena };

void robot_start(StartFamily family, std::uint64_t seed, std::uint64_t trial, const Eigen::MatrixXd& target,
                 Eigen::MatrixXd& start, Eigen::VectorXd& headings) {
  const int m = static_cast<int>(target.cols());
  Rng rng(seed, {9, family == StartFamily::near ? 0u : 1u, trial});
  start.resize(2, m);
  headings.resize(m);
  for (int k = 0; k < m;) {
    double x, y;
    if (family == StartFamily::near)
      x = target(0, k) + rng.uniform(-0.5, 0.5), y = target(1, k) + rng.uniform(-0.5, 0.5);
    else
      x = rng.uniform(-1.5, 1.5), y = rng.uniform(-0.9, 0.9);
    bool clear = true;
    for (int j = 0; j < k; ++j) clear = clear && std::hypot(start(0, j) - x, start(1, j) - y) >= 0.2;
    if (!clear) continue;
    start(0, k) = x, start(1, k) = y;
    ++k;
  }
  for (int k = 0; k < m; ++k) headings[k] = rng.uniform(-std::numbers::pi, std::numbers::pi);
}

// X_eq mirrored (y -> -y): the gradient law's distances cannot tell it from X_eq.
Eigen::MatrixXd mirrored(Eigen::MatrixXd x) {
  x.row(1) *= -1.0;
  return x;
}

// The steps of experiment 9, in their own namespace: a unity batch also holds the swaps' Trial and kDuration.
namespace unicycles {

constexpr double kThreshold = 0.01, kDuration = 60.0;

AgentModel robot_model() { return UnicycleBody{.offset = 0.08, .max_speed = 0.2, .max_turn_rate = 3.6}; }

ExperimentResult describe_experiment(int seeds, double k_gradient) {
  return new_experiment(
      "9-unicycle-formation",
      "Beyond the paper: a formation of differential-drive robots (unicycles) from random positions and "
      "headings",
      "Not in the paper (its agents are single integrators). Driving each robot's ranging point by "
      "offset-point "
      "control under Robotarium-like speed and turn-rate limits, the distance-coupled law forms the shape "
      "from "
      "every start near the shape whatever the headings; the gradient law is run from the same starts for "
      "comparison.",
      {"C = alpha I with alpha = -5 (paper); pairs: all (paper); exact distances",
       "integrator: explicit Euler, dt = 0.01 s; control.period 0.03 s (about the Robotarium's 33 Hz loop), "
       "no "
       "delay (chosen here)"},
      {"X_eq: 8 robots (-0.6,-0.3), (0,-0.45), (0.6,-0.3), (0.75,0.15), (0.3,0.45), (-0.15,0.5), "
       "(-0.55,0.2), "
       "(0.1,0.05) m, not mirror-symmetric (chosen here)",
       "agent_model: unicycle, offset 0.08 m (tag ahead of the axle), max_speed 0.2 m/s, max_turn_rate 3.6 "
       "rad/s "
       "(GRITS-bot-like limits, chosen here)",
       "starts: headings uniform in [-180, 180) degrees; ranging points at least 0.2 m apart, either X_eq + "
       "U[-0.5, 0.5] m (near, what the claim is about) or uniform in the arena [-1.5, 1.5] x [-0.9, 0.9] m "
       "(arena, "
       "reported beside it); " +
           std::to_string(seeds) + " seeds of each (chosen here)",
       "gradient law: k = " + number(k_gradient) +
           " (its slowest linearised rate at X_eq equals |alpha|), complete "
           "graph (chosen here)",
       "converged: W < 0.01 m within " + number(kDuration) +
           " s; the shown runs (the first near start) go on to W < 1e-6 (chosen "
           "here)"});
}

// One start (near or arena, a seed) under both laws.
struct Trial {
  RunStatus status[2];
  double time[2], final_W[2], mirror_W[2];
};

// Trials 0 .. seeds - 1 start near the shape, the next seeds anywhere in the arena.
std::vector<Trial> run_trials(const std::vector<FormationProblem>& problems, const Eigen::MatrixXd& target,
                              const SimulationOptions& o, int seeds, const ReproduceOptions& options) {
  const StartFamily families[2] = {StartFamily::near, StartFamily::arena};
  std::vector<Trial> trials(2 * static_cast<std::size_t>(seeds));
  parallel_for(trials.size(), options.threads, [&](std::size_t task, int) {
    const std::size_t family = task / static_cast<std::size_t>(seeds),
                      t = task % static_cast<std::size_t>(seeds);
    Eigen::MatrixXd start;
    Eigen::VectorXd headings;
    robot_start(families[family], options.seed, t, target, start, headings);
    KabschAligner aligner(2, static_cast<int>(target.cols()));
    for (int law = 0; law < 2; ++law) {
      FormationProblem p = problems[law];
      p.start_headings = headings;
      const FormationResult res = simulate_formation(p, start, o, derive_seed(options.seed, {9, family, t}));
      trials[task].status[law] = res.status;
      trials[task].time[law] = res.time;
      trials[task].final_W[law] = res.final_W;
      trials[task].mirror_W[law] = aligner.formation_error(res.final_positions, mirrored(target));
    }
  });
  return trials;
}

// The shown runs: the first start near the shape, both laws, recorded every 0.05 s to W < 1e-6;
// their CSVs and path data staged in `out`, their figures appended to `figures`.
std::vector<FormationResult> shown_runs(const std::vector<FormationProblem>& problems,
                                        SimulationOptions shown, const Eigen::MatrixXd& target,
                                        const ReproduceOptions& options, io::StagedOutput& out,
                                        std::vector<plot::Figure>& figures) {
  Eigen::MatrixXd start;
  Eigen::VectorXd headings;
  robot_start(StartFamily::near, options.seed, 0, target, start, headings);
  shown.converged_below = 1e-6;
  shown.record_every = 5;
  std::vector<FormationResult> results(2);
  for (int law = 0; law < 2; ++law) {
    FormationProblem p = problems[law];
    p.start_headings = headings;
    ShownRun run(static_cast<int>(target.cols()), robot_model().state_column_names(2));
    results[law] = simulate_formation(p, start, shown, derive_seed(options.seed, {9, 0, 0}), &run);
    const std::string file = kLawFiles[law];
    out.write("trajectory_" + file + ".csv", run.csv.trajectory_csv());
    out.write("metrics_" + file + ".csv", run.csv.metrics_csv());
    out.write("paths_" + file + ".dat", run.paths.text());
    figures.push_back(paths_figure(
        "paths_" + file,
        std::string("Unicycles under the ") + kLawNames[law] + " law from random headings (first seed)",
        "paths_" + file + ".dat", p, results[law], run, start, headings, 0.15));
  }
  return results;
}

// The counts per start family and law ([family][law]) and seeds.csv, a row per start.
struct Tally {
  int converged[2][2] = {}, mirror[2][2] = {}, diverged[2][2] = {};
  std::vector<double> times[2][2];
  double median_time[2][2] = {};
  std::string table;
};

Tally tally(const std::vector<Trial>& trials, int seeds) {
  Tally c;
  c.table =
      "start,seed,dc_status,dc_time,dc_final_W,dc_mirror_W,gradient_status,gradient_time,"
      "gradient_final_W,gradient_mirror_W\n";
  for (std::size_t task = 0; task < trials.size(); ++task) {
    const std::size_t family = task / static_cast<std::size_t>(seeds);
    const Trial& tr = trials[task];
    c.table +=
        std::string(family ? "arena" : "near") + "," + std::to_string(task % static_cast<std::size_t>(seeds));
    for (int law = 0; law < 2; ++law) {
      c.table += "," + std::string(to_string(tr.status[law])) + "," + number(tr.time[law]) + "," +
                 number(tr.final_W[law]) + "," + number(tr.mirror_W[law]);
      const bool ok = tr.status[law] == RunStatus::converged;
      c.converged[family][law] += ok;
      c.diverged[family][law] += tr.status[law] == RunStatus::diverged;
      c.mirror[family][law] += !ok && tr.mirror_W[law] < kThreshold;
      if (ok) c.times[family][law].push_back(tr.time[law]);
    }
    c.table += "\n";
  }
  for (int family = 0; family < 2; ++family)
    for (int law = 0; law < 2; ++law) c.median_time[family][law] = median(c.times[family][law]);
  return c;
}

void render_error_figure(const std::filesystem::path& dir) {
  plot::Figure w =
      plot::error_figure("formation_error", "W(t) of both laws from the same start and headings (first seed)",
                         "metrics_distance_coupled.csv", "W", 0, true);
  w.series[0].title = "distance-coupled";
  plot::add_error_series(w, "metrics_gradient.csv", "W", 0, "gradient", plot::colour(2));
  w.ylabel = "W (m)";
  w.xlabel = "t (s)";
  w.preamble.push_back("set arrow from graph 0, first " + number(kThreshold) + " to graph 1, first " +
                       number(kThreshold) + " nohead dt 2 lc rgb '#555555'");
  w.preamble.push_back("set label 'W = " + number(kThreshold) + " m' at graph 0.02, first " +
                       number(kThreshold * 1.6) + " textcolor rgb '#555555'");
  render_or_warn(w, dir);
}

nlohmann::json experiment_numbers(const Tally& c, const std::vector<FormationResult>& shown, int seeds,
                                  double k_gradient) {
  nlohmann::json starts = nlohmann::json::object();
  for (int family = 0; family < 2; ++family) {
    nlohmann::json laws = nlohmann::json::object();
    for (int law = 0; law < 2; ++law)
      laws[kLawNames[law]] = {
          {"converged", c.converged[family][law]},
          {"converged_fraction", static_cast<double>(c.converged[family][law]) / seeds},
          {"diverged", c.diverged[family][law]},
          {"ended_in_mirror_image", c.mirror[family][law]},
          {"median_time_to_threshold",
           c.times[family][law].empty() ? nlohmann::json() : nlohmann::json(c.median_time[family][law])}};
    starts[family ? "arena" : "near"] = laws;
  }
  nlohmann::json shown_numbers = nlohmann::json::object();
  for (int law = 0; law < 2; ++law)
    shown_numbers[kLawNames[law]] = {{"status", std::string(to_string(shown[law].status))},
                                     {"time", shown[law].time},
                                     {"final_W", shown[law].final_W}};
  return {{"seeds", seeds},
          {"threshold_W", kThreshold},
          {"gradient_gain", k_gradient},
          {"starts", starts},
          {"shown", shown_numbers}};
}

std::string finding(const Tally& c, int seeds) {
  std::ostringstream f;
  f << "from " << seeds << " starts near the shape with random headings the distance-coupled law reaches W < "
    << kThreshold << " m in " << c.converged[0][0] << " (median " << c.median_time[0][0]
    << " s), the gradient law in " << c.converged[0][1];
  if (!c.times[0][1].empty()) f << " (median " << c.median_time[0][1] << " s)";
  f << ", " << c.mirror[0][1] << " of its runs ending in the mirror image; from " << seeds
    << " starts anywhere in the arena the distance-coupled law converges in " << c.converged[1][0] << " ("
    << c.diverged[1][0] << " diverge), the gradient law in " << c.converged[1][1] << " (" << c.mirror[1][1]
    << " mirror images).";
  return f.str();
}

}  // namespace unicycles
}  // namespace
}  // namespace field

ExperimentResult unicycle_formation(const ReproduceOptions& options) {
  using namespace field;
  const int seeds = options.quick ? 6 : 20;
  const Eigen::MatrixXd target = robot_formation();
  const double k_gradient = matched_gradient_gain(target);
  ExperimentResult r = unicycles::describe_experiment(seeds, k_gradient);
  const std::filesystem::path dir = options.out_dir / r.id;

  std::vector<FormationProblem> problems;
  for (int law = 0; law < 2; ++law) {
    FormationScenario s = law_scenario(target, law, k_gradient);
    s.model = unicycles::robot_model();
    s.control.period = 0.03;
    problems.push_back(prepare_formation(s));
  }
  SimulationOptions o;
  o.dt = kFieldDt;
  o.duration = unicycles::kDuration;
  o.converged_below = unicycles::kThreshold;
  o.diverged_above = 1e3;
  const std::vector<unicycles::Trial> trials = unicycles::run_trials(problems, target, o, seeds, options);

  io::StagedOutput out(dir);
  std::vector<plot::Figure> figures;
  const std::vector<FormationResult> shown =
      unicycles::shown_runs(problems, o, target, options, out, figures);
  const unicycles::Tally counts = unicycles::tally(trials, seeds);
  out.write("seeds.csv", counts.table);
  out.commit();
  for (const auto& f : figures) render_or_warn(f, dir);
  unicycles::render_error_figure(dir);
  r.figures = {
      {r.id + "/paths_distance_coupled.png",
       "Ranging-point paths of the eight robots under the distance-coupled law, headings at t = 0 as arrows, "
       "the target shape fitted onto the end (dashed)."},
      {r.id + "/paths_gradient.png", "The same start and headings under the gradient law."},
      {r.id + "/formation_error.png",
       "W(t) (eq:formation_error) of both runs on a log scale; dashed: W = 0.01 m."}};
  r.numbers = unicycles::experiment_numbers(counts, shown, seeds, k_gradient);
  r.agrees = counts.converged[0][0] == seeds && shown[0].status == RunStatus::converged;
  r.finding = unicycles::finding(counts, seeds);
  return r;
}

}  // namespace dcoupling::experiments
