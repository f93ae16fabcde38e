// Beyond the paper: formation control on robot-like agents and radios. Experiment 9 drives
// differential-drive robots (unicycles, Robotarium-like limits) from random positions and
// headings; experiment 10 runs a formation whose ranges have NLOS outliers and dropouts.
// Both compare the distance-coupled law (eq:formation_control) with the gradient baseline
// from the same starts and the same measurement draws.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "dcoupling/analysis/formation_linearization.hpp"
#include "dcoupling/experiments/reproduce.hpp"
#include "dcoupling/io/formation_output.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/plot/figures.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/studies/parallel.hpp"
#include "experiment_support.hpp"

namespace dcoupling::experiments {
// Named, so that a unity batch with the other experiment files sees no clashes.
namespace field {
namespace {

constexpr double kFieldDt = 0.01;  // chosen here
const char* const kLawNames[2] = {"distance-coupled", "gradient"};
const char* const kLawFiles[2] = {"distance_coupled", "gradient"};

// The gradient gain k whose slowest linearised rate at X_eq equals |alpha| (the rate of
// the distance-coupled law's agent modes), so both laws are equally fast near the target.
// The gradient Jacobian -2k R^T R is linear in k.
double matched_gradient_gain(const Eigen::MatrixXd& target) {
  const FormationLinearization unit =
      linearize_formation(FormationLawVariant{GradientFormation(target, 1.0)});
  return kAlpha / unit.largest_transverse_real_part;
}

FormationScenario law_scenario(const Eigen::MatrixXd& target, std::size_t law, double gradient_gain) {
  FormationScenario s;
  s.formation = target;
  s.law = compared_laws(gradient_gain)[law];
  s.noise = NoiseModel::exact();
  return s;
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t h = v.size() / 2;
  return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

std::string number(double v) { return io::format_number(v); }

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
  io::FormationCsvRecorder csv;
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

}  // namespace
}  // namespace field

ExperimentResult unicycle_formation(const ReproduceOptions& options) {
  using namespace field;
  const int seeds = options.quick ? 6 : 20;
  constexpr double threshold = 0.01, duration = 60.0;
  const Eigen::MatrixXd target = robot_formation();
  const int m = static_cast<int>(target.cols());
  const double k_gradient = matched_gradient_gain(target);
  AgentModel robot;
  robot.dynamics = AgentDynamics::unicycle;
  robot.offset = 0.08;
  robot.max_speed = 0.2;
  robot.max_turn_rate = 3.6;
  ExperimentResult r = new_experiment(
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
       "converged: W < 0.01 m within " + number(duration) +
           " s; the shown runs (the first near start) go on to W < 1e-6 (chosen "
           "here)"});
  const std::filesystem::path dir = options.out_dir / r.id;

  std::vector<FormationProblem> problems;
  for (int law = 0; law < 2; ++law) {
    FormationScenario s = law_scenario(target, law, k_gradient);
    s.model = robot;
    s.control.period = 0.03;
    problems.push_back(prepare_formation(s));
  }
  SimulationOptions o;
  o.dt = kFieldDt;
  o.duration = duration;
  o.converged_below = threshold;
  o.diverged_above = 1e3;

  // Trials 0 .. seeds - 1 start near the shape, the next seeds anywhere in the arena.
  struct Trial {
    RunStatus status[2];
    double time[2], final_W[2], mirror_W[2];
  };
  const StartFamily families[2] = {StartFamily::near, StartFamily::arena};
  std::vector<Trial> trials(2 * static_cast<std::size_t>(seeds));
  parallel_for(trials.size(), options.threads, [&](std::size_t task, int) {
    const std::size_t family = task / static_cast<std::size_t>(seeds),
                      t = task % static_cast<std::size_t>(seeds);
    Eigen::MatrixXd start;
    Eigen::VectorXd headings;
    robot_start(families[family], options.seed, t, target, start, headings);
    KabschAligner aligner(2, m);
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

  // The shown runs: the first start near the shape, both laws, recorded every 0.05 s to W < 1e-6.
  Eigen::MatrixXd start;
  Eigen::VectorXd headings;
  robot_start(StartFamily::near, options.seed, 0, target, start, headings);
  SimulationOptions shown = o;
  shown.converged_below = 1e-6;
  shown.record_every = 5;
  io::StagedOutput out(dir);
  std::vector<plot::Figure> figures;
  std::vector<FormationResult> shown_result(2);
  for (int law = 0; law < 2; ++law) {
    FormationProblem p = problems[law];
    p.start_headings = headings;
    ShownRun run(m, robot.state_column_names(2));
    shown_result[law] = simulate_formation(p, start, shown, derive_seed(options.seed, {9, 0, 0}), &run);
    const std::string file = kLawFiles[law];
    out.write("trajectory_" + file + ".csv", run.csv.trajectory_csv());
    out.write("metrics_" + file + ".csv", run.csv.metrics_csv());
    out.write("paths_" + file + ".dat", run.paths.text());
    figures.push_back(paths_figure(
        "paths_" + file,
        std::string("Unicycles under the ") + kLawNames[law] + " law from random headings (first seed)",
        "paths_" + file + ".dat", p, shown_result[law], run, start, headings, 0.15));
  }
  std::string table =
      "start,seed,dc_status,dc_time,dc_final_W,dc_mirror_W,gradient_status,gradient_time,"
      "gradient_final_W,gradient_mirror_W\n";
  // [family][law]
  int converged[2][2] = {}, mirror[2][2] = {}, diverged[2][2] = {};
  std::vector<double> times[2][2];
  for (std::size_t task = 0; task < trials.size(); ++task) {
    const std::size_t family = task / static_cast<std::size_t>(seeds);
    const Trial& tr = trials[task];
    table +=
        std::string(family ? "arena" : "near") + "," + std::to_string(task % static_cast<std::size_t>(seeds));
    for (int law = 0; law < 2; ++law) {
      table += "," + std::string(to_string(tr.status[law])) + "," + number(tr.time[law]) + "," +
               number(tr.final_W[law]) + "," + number(tr.mirror_W[law]);
      const bool ok = tr.status[law] == RunStatus::converged;
      converged[family][law] += ok;
      diverged[family][law] += tr.status[law] == RunStatus::diverged;
      mirror[family][law] += !ok && tr.mirror_W[law] < threshold;
      if (ok) times[family][law].push_back(tr.time[law]);
    }
    table += "\n";
  }
  out.write("seeds.csv", table);
  out.commit();
  for (const auto& f : figures) render_or_warn(f, dir);
  plot::Figure w =
      plot::error_figure("formation_error", "W(t) of both laws from the same start and headings (first seed)",
                         "metrics_distance_coupled.csv", "W", 0, true);
  w.series[0].title = "distance-coupled";
  plot::add_error_series(w, "metrics_gradient.csv", "W", 0, "gradient", plot::colour(2));
  w.ylabel = "W (m)";
  w.xlabel = "t (s)";
  w.preamble.push_back("set arrow from graph 0, first " + number(threshold) + " to graph 1, first " +
                       number(threshold) + " nohead dt 2 lc rgb '#555555'");
  w.preamble.push_back("set label 'W = " + number(threshold) + " m' at graph 0.02, first " +
                       number(threshold * 1.6) + " textcolor rgb '#555555'");
  render_or_warn(w, dir);
  r.figures = {
      {r.id + "/paths_distance_coupled.png",
       "Ranging-point paths of the eight robots under the distance-coupled law, headings at t = 0 as arrows, "
       "the target shape fitted onto the end (dashed)."},
      {r.id + "/paths_gradient.png", "The same start and headings under the gradient law."},
      {r.id + "/formation_error.png",
       "W(t) (eq:formation_error) of both runs on a log scale; dashed: W = 0.01 m."}};
  nlohmann::json starts = nlohmann::json::object();
  double median_time[2][2];
  for (int family = 0; family < 2; ++family) {
    nlohmann::json laws = nlohmann::json::object();
    for (int law = 0; law < 2; ++law) {
      median_time[family][law] = median(times[family][law]);
      laws[kLawNames[law]] = {
          {"converged", converged[family][law]},
          {"converged_fraction", static_cast<double>(converged[family][law]) / seeds},
          {"diverged", diverged[family][law]},
          {"ended_in_mirror_image", mirror[family][law]},
          {"median_time_to_threshold",
           times[family][law].empty() ? nlohmann::json() : nlohmann::json(median_time[family][law])}};
    }
    starts[family ? "arena" : "near"] = laws;
  }
  nlohmann::json shown_numbers = nlohmann::json::object();
  for (int law = 0; law < 2; ++law)
    shown_numbers[kLawNames[law]] = {{"status", std::string(to_string(shown_result[law].status))},
                                     {"time", shown_result[law].time},
                                     {"final_W", shown_result[law].final_W}};
  r.numbers = {{"seeds", seeds},
               {"threshold_W", threshold},
               {"gradient_gain", k_gradient},
               {"starts", starts},
               {"shown", shown_numbers}};
  r.agrees = converged[0][0] == seeds && shown_result[0].status == RunStatus::converged;
  std::ostringstream f;
  f << "from " << seeds << " starts near the shape with random headings the distance-coupled law reaches W < "
    << threshold << " m in " << converged[0][0] << " (median " << median_time[0][0]
    << " s), the gradient law in " << converged[0][1];
  if (!times[0][1].empty()) f << " (median " << median_time[0][1] << " s)";
  f << ", " << mirror[0][1] << " of its runs ending in the mirror image; from " << seeds
    << " starts anywhere in the arena the distance-coupled law converges in " << converged[1][0] << " ("
    << diverged[1][0] << " diverge), the gradient law in " << converged[1][1] << " (" << mirror[1][1]
    << " mirror images).";
  r.finding = f.str();
  return r;
}

}  // namespace dcoupling::experiments

namespace dcoupling::experiments {
namespace field {
namespace {

// ---- 10: range faults -------------------------------------------------------------------

// Chosen here: six agents about 7 m across (a room with UWB radios), one inside the hull.
Eigen::MatrixXd room_formation() {
  Eigen::MatrixXd x(2, 6);
  x << 0.0, 4.0, 6.0, 3.0, -1.0, 2.2,  //
      0.0, -0.5, 3.0, 5.5, 4.0, 2.4;
  return x;
}

// W(t) averaged over t >= from, and the metrics rows of a shown run.
struct TailAverage : FormationObserver {
  explicit TailAverage(double from_time, int csv_every = 0) : from(from_time), every(csv_every) {
    if (every) csv = "t,W\n";
  }
  void on_sample(double t, const Eigen::MatrixXd&, const Eigen::MatrixXd*, double W) override {
    if (t >= from - 1e-9) sum += W, ++count;
    if (every && samples++ % every == 0) {
      io::append_number(csv, io::rounded_time(t));
      csv += ",";
      io::append_number(csv, W);
      csv += "\n";
    }
  }
  double mean() const { return count ? sum / static_cast<double>(count) : std::nan(""); }
  double from, sum = 0.0;
  std::int64_t count = 0, samples = 0;
  int every;
  std::string csv;
};

}  // namespace
}  // namespace field

ExperimentResult formation_range_faults(const ReproduceOptions& options) {
  using namespace field;
  const int seeds = options.quick ? 5 : 20;
  constexpr double duration = 30.0, tail_from = 20.0, perturbation = 1.0, settled_per_agent = 0.5;
  const Eigen::MatrixXd target = room_formation();
  const double agents = static_cast<double>(target.cols());
  const double k_gradient = matched_gradient_gain(target);
  NoiseModel conditions[3] = {NoiseModel::exact(), NoiseModel::uniform(0.05), NoiseModel::uniform(0.05)};
  conditions[2].dropout = 0.1;
  conditions[2].outlier_probability = 0.05;
  conditions[2].outlier_low = 0.5;
  conditions[2].outlier_high = 3.0;
  const char* const condition_names[3] = {"noise-free", "noise", "faults"};
  ExperimentResult r = new_experiment(
      "10-formation-range-faults",
      "Beyond the paper: a formation whose ranges have 5% NLOS outliers and 10% dropouts, distance-coupled "
      "against "
      "gradient",
      "Not in the paper (its noise is bounded and every range arrives). With 5% NLOS outliers and 10% "
      "dropouts on "
      "top of the range noise, the distance-coupled formation still settles in a neighbourhood of X_eq: no "
      "run "
      "diverges and, in every seed, W averaged over the last 10 s is below 0.5 m per agent, the smallest "
      "NLOS "
      "excess (the faults cost less than one outlier on every agent).",
      {"C = alpha I with alpha = -5 (paper); pairs: all (paper)",
       "integrator: explicit Euler, dt = 0.01 s: ranges measured at every step, 100 Hz (chosen here)"},
      {"X_eq: 6 agents (0,0), (4,-0.5), (6,3), (3,5.5), (-1,4), (2.2,2.4) m, single integrators (chosen "
       "here)",
       "X(0) = X_eq + U[-1, 1] m, the same for both laws and all three range conditions; duration 30 s; " +
           std::to_string(seeds) + " seeds (chosen here)",
       "ranges: noise-free; noise = d + U[-0.05, 0.05] m; faults = that noise, then outliers d + U[0.5, 3.0] "
       "m "
       "with probability 0.05 and dropouts with probability 0.1 (issue's values); a dropped range: the "
       "distance-coupled agent estimates from the rest (holding its command without n + 1), the gradient law "
       "leaves that edge out (chosen here / docs/scenarios.md)",
       "gradient law: k = " + number(k_gradient) +
           " (its slowest linearised rate at X_eq equals |alpha|), complete "
           "graph; both laws draw the same range errors (chosen here)",
       "figure of merit: W averaged over t in [20, 30] s, per seed; medians over the seeds (chosen here)"});
  const std::filesystem::path dir = options.out_dir / r.id;
  std::vector<FormationProblem> problems;  // [law * 3 + condition]
  for (int law = 0; law < 2; ++law)
    for (const NoiseModel& noise : conditions) {
      FormationScenario s = law_scenario(target, law, k_gradient);
      s.start.perturbation = perturbation;
      s.noise = noise;
      problems.push_back(prepare_formation(s));
    }
  SimulationOptions o;
  o.dt = kFieldDt;
  o.duration = duration;
  o.converged_below = 0.0;  // the whole duration: the tail is the measure
  o.diverged_above = 1e4;
  FormationScenario start_scenario = law_scenario(target, 0, k_gradient);
  start_scenario.start.perturbation = perturbation;

  struct Run {
    RunStatus status = RunStatus::max_time;
    double initial_W = 0, final_W = 0, tail_W = 0;
  };
  const std::size_t per_seed = problems.size();
  std::vector<Run> runs(static_cast<std::size_t>(seeds) * per_seed);
  std::vector<std::string> shown_csv(per_seed);
  parallel_for(runs.size(), options.threads, [&](std::size_t task, int) {
    const std::size_t t = task / per_seed, which = task % per_seed;
    const Eigen::MatrixXd start = formation_start(start_scenario, derive_seed(options.seed, {10, t}));
    TailAverage tail(tail_from, t == 0 ? 5 : 0);
    const FormationResult res =
        simulate_formation(problems[which], start, o, derive_seed(options.seed, {10, t, 1}), &tail);
    runs[task] = {res.status, res.initial_W, res.final_W, tail.mean()};
    if (t == 0) shown_csv[which] = tail.csv;
  });

  std::string table = "seed,law,ranges,status,initial_W,final_W,tail_mean_W\n";
  std::vector<double> tails[2][3];
  int diverged[2][3] = {}, within[2][3] = {};
  for (std::size_t task = 0; task < runs.size(); ++task) {
    const std::size_t t = task / per_seed, which = task % per_seed;
    const int law = static_cast<int>(which / 3), c = static_cast<int>(which % 3);
    const Run& run = runs[task];
    table += std::to_string(t) + "," + kLawNames[law] + "," + condition_names[c] + "," +
             std::string(to_string(run.status)) + "," + number(run.initial_W) + "," + number(run.final_W) +
             "," + number(run.tail_W) + "\n";
    diverged[law][c] += run.status == RunStatus::diverged;
    // A diverged run counts as not settled (its tail is not a number).
    within[law][c] += run.status != RunStatus::diverged && run.tail_W < settled_per_agent * agents;
    tails[law][c].push_back(run.status == RunStatus::diverged ? std::numeric_limits<double>::infinity()
                                                              : run.tail_W);
  }
  io::StagedOutput out(dir);
  out.write("seeds.csv", table);
  for (std::size_t which = 0; which < per_seed; ++which)
    out.write(std::string("metrics_") + kLawFiles[which / 3] + "_" + condition_names[which % 3] + ".csv",
              shown_csv[which]);
  out.commit();

  plot::Figure w;
  w.name = "formation_error";
  w.title = "W(t), first seed: faults (5% NLOS, 10% dropouts), noise only, noise-free";
  w.xlabel = "t (s)";
  w.ylabel = "W (m)";
  w.log_y = true;
  const std::string dash[3] = {" dt 2 lw 1.5", " lw 1", " lw 2"};
  for (int law = 0; law < 2; ++law)
    for (int c = 2; c >= 0; --c)
      w.series.push_back(
          {std::string("metrics_") + kLawFiles[law] + "_" + condition_names[c] + ".csv", "1:2",
           std::string(kLawNames[law]) + ", " + condition_names[c],
           "lines" + dash[c] + " lc rgb '" + plot::colour(law ? (c == 1 ? 3 : 2) : (c == 1 ? 1 : 0)) + "'",
           ""});
  // The noise-free runs reach rounding (1e-14): cut there so the noisy levels stay readable.
  w.preamble.push_back("set yrange [1e-4:*]");
  w.preamble.push_back("set arrow from first " + number(tail_from) + ", graph 0 to first " +
                       number(tail_from) + ", graph 1 nohead dt 3 lc rgb '#888888'");
  render_or_warn(w, dir);
  r.figures = {
      {r.id + "/formation_error.png",
       "W(t) (eq:formation_error) of both laws from the same start: with outliers and dropouts (thick), with "
       "range noise only (thin), noise-free (dashed, cut at 1e-4); the tail average is taken right of the "
       "dotted line."}};

  double med[2][3];
  nlohmann::json laws = nlohmann::json::object();
  for (int law = 0; law < 2; ++law) {
    nlohmann::json by = nlohmann::json::object();
    for (int c = 0; c < 3; ++c) {
      med[law][c] = median(tails[law][c]);
      by[condition_names[c]] = {
          {"median_tail_mean_W", std::isfinite(med[law][c]) ? nlohmann::json(med[law][c]) : nlohmann::json()},
          {"diverged", diverged[law][c]},
          {"settled", within[law][c]}};
    }
    by["faults_over_noise"] = med[law][2] / med[law][1];
    by["faults_minus_noise"] = med[law][2] - med[law][1];
    laws[kLawNames[law]] = by;
  }
  r.numbers = {{"seeds", seeds}, {"gradient_gain", k_gradient}, {"tail_from", tail_from}, {"laws", laws}};
  r.agrees = diverged[0][2] == 0 && within[0][2] == seeds;
  // Degradation: the W the faults add to the noise-only level (the two laws' noise-only
  // levels differ, so a ratio would reward the noisier one); the ratio is reported too.
  const double added[2] = {med[0][2] - med[0][1], med[1][2] - med[1][1]};
  const double ratio[2] = {med[0][2] / med[0][1], med[1][2] / med[1][1]};
  const int better = added[0] <= added[1] ? 0 : 1;
  std::ostringstream f;
  f << "median over " << seeds << " seeds of W averaged over the last 10 s: distance-coupled " << med[0][1]
    << " m with noise only, " << med[0][2] << " m with outliers and dropouts (x" << ratio[0] << "), gradient "
    << med[1][1] << " -> " << med[1][2] << " m (x" << ratio[1] << "); the " << kLawNames[better]
    << " law degrades less: the faults add " << added[better] << " m to its W against " << added[1 - better]
    << " m (" << 100.0 * (1.0 - added[better] / added[1 - better]) << "% less); diverged: " << diverged[0][2]
    << " distance-coupled, " << diverged[1][2] << " gradient; below 0.5 m per agent: " << within[0][2]
    << " and " << within[1][2] << " of " << seeds << ".";
  r.finding = f.str();
  return r;
}

}  // namespace dcoupling::experiments
