// Experiments 4-6 of the paper (§ distance-coupled formation results), experiment 6 also for
// the gradient baseline on the same starts.
#include <cmath>
#include <memory>
#include <numbers>
#include <sstream>

#include "dcoupling/experiments/reproduce.hpp"
#include "dcoupling/geometry/transform.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/io/roa_output.hpp"
#include "dcoupling/plot/figures.hpp"
#include "dcoupling/scenario/detail/summary_json.hpp"
#include "dcoupling/scenario/formation_output.hpp"
#include "dcoupling/scenario/homing_output.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/studies/parallel.hpp"
#include "dcoupling/studies/sweep.hpp"
#include "dcoupling/studies/sweep_schedule.hpp"
#include "experiment_support.hpp"

namespace dcoupling::experiments {
namespace {

// Chosen here: an irregular pentagon about 40 units across (the paper's shape is not given).
Eigen::MatrixXd pentagon() {
  Eigen::MatrixXd x(2, 5);
  x << 0, 30, 40, 15, -10, 0, 0, 25, 40, 25;
  return x;
}

// Chosen here for experiment 6 (p = 4 in the paper): a 10 x 10 square centred on the origin,
// so R rotates the group about its own centroid.
Eigen::MatrixXd square() {
  Eigen::MatrixXd x(2, 4);
  x << -5, 5, 5, -5, -5, -5, 5, 5;
  return x;
}

// law: 0 distance-coupled, 1 gradient (compared_laws, k = 0.05).
FormationScenario formation_scenario(const Eigen::MatrixXd& target, std::size_t law, double perturbation) {
  FormationScenario s;
  s.formation = target;
  s.law = compared_laws(0.05)[law];
  s.start.perturbation = perturbation;
  s.noise = NoiseModel::exact();
  return s;
}

SimulationOptions formation_options(double duration) {
  SimulationOptions o;
  o.dt = 0.01;
  o.duration = duration;
  o.converged_below = 1e-6;
  o.diverged_above = 1e6;
  return o;
}

std::vector<std::string> formation_parameters() {
  return {"C = alpha I with alpha = -5 (paper); pairs: all (paper)",
          "integrator: explicit Euler, dt = 0.01 (chosen here)",
          "converged when W < 1e-6, diverged when a coordinate leaves [-1e6, 1e6] (chosen here)"};
}

}  // namespace

ExperimentResult formation_large_perturbation(const ReproduceOptions& options) {
  const int trials = options.quick ? 40 : 400;
  ExperimentResult r = new_experiment(
      "4-formation", "Formation from X_eq + U[-25, 25] (fig:multi_formation)",
      "The formation error W(X) converges \"in this case\" (a single run).", formation_parameters(),
      {"X_eq: pentagon (0,0), (30,0), (40,25), (15,40), (-10,25) (chosen here); R = I (paper)",
       "X(0) = X_eq + U[-25, 25] (paper); duration 20 (chosen here)",
       "fraction that converge: " + std::to_string(trials) +
           " seeded starts of the same size (beyond the paper)"});
  const std::filesystem::path dir = options.out_dir / r.id;
  const FormationScenario s = formation_scenario(pentagon(), 0, 25.0);
  const FormationProblem problem = prepare_formation(s);
  const SimulationOptions o = formation_options(20.0);
  // The shown run: the first seed whose start converges (the paper shows one such run).
  std::vector<RunStatus> outcomes(static_cast<std::size_t>(trials));
  parallel_for(outcomes.size(), options.threads, [&](std::size_t t, int) {
    outcomes[t] = simulate_formation(problem, formation_start(s, derive_seed(options.seed, {4, t})), o,
                                     derive_seed(options.seed, {4, t, 1}))
                      .status;
  });
  int converged = 0, diverged = 0;
  std::size_t shown = 0;
  bool found = false;
  for (std::size_t t = 0; t < outcomes.size(); ++t) {
    converged += outcomes[t] == RunStatus::converged;
    diverged += outcomes[t] == RunStatus::diverged;
    if (!found && outcomes[t] == RunStatus::converged) shown = t, found = true;
  }
  const Eigen::MatrixXd start = formation_start(s, derive_seed(options.seed, {4, shown}));
  scenario::FormationCsvRecorder recorder(2, true);
  const FormationResult run =
      simulate_formation(problem, start, o, derive_seed(options.seed, {4, shown, 1}), &recorder);
  io::StagedOutput out(dir);
  out.write("trajectory.csv", recorder.trajectory_csv());
  out.write("metrics.csv", recorder.metrics_csv());
  std::string fractions = "trials,converged,diverged,undecided\n" + std::to_string(trials) + "," +
                          std::to_string(converged) + "," + std::to_string(diverged) + "," +
                          std::to_string(trials - converged - diverged) + "\n";
  out.write("convergence_fraction.csv", fractions);
  out.commit();
  plot::Figure paths = plot::trajectory_figure("trajectory", "Formation from X_eq + U[-25, 25]: agent paths",
                                               "trajectory.csv", 5, false);
  plot::add_formation_outline(paths, run.final_positions,
                              plot::fitted_target(problem.target_in_force(run.shape), run.alignment.rotation,
                                                  run.alignment.translation));
  render_or_warn(paths, dir);
  render_or_warn(
      plot::error_figure("formation_error", "Formation error W(X) over time", "metrics.csv", "W", 0, true),
      dir);
  r.figures = {{r.id + "/trajectory.png",
                "Paths of the five agents from a start perturbed by up to 25 per coordinate."},
               {r.id + "/formation_error.png", "W(X) (eq:formation_error) on a log scale for the same run."}};
  const double fraction = static_cast<double>(converged) / trials;
  r.numbers = {{"shown_seed_index", shown},
               {"shown_status", std::string(to_string(run.status))},
               {"shown_initial_W", run.initial_W},
               {"shown_final_W", run.final_W},
               {"trials", trials},
               {"converged", converged},
               {"diverged", diverged},
               {"converged_fraction", fraction}};
  r.agrees = found && run.status == RunStatus::converged;
  std::ostringstream f;
  f << "the shown run (seed index " << shown << ") goes from W = " << run.initial_W << " to " << run.final_W
    << " (" << to_string(run.status) << "); of " << trials << " seeded starts of this size " << converged
    << " converge (" << fraction * 100 << "%), " << diverged << " diverge.";
  r.finding = f.str();
  return r;
}

ExperimentResult formation_translated_groups(const ReproduceOptions& options) {
  ExperimentResult r = new_experiment(
      "5-translated-groups", "Two groups, X2(0) = X1(0) + r (fig:multi_offset)",
      "Both groups follow the same trajectory, offset by r, and end offset by r.", formation_parameters(),
      {"X_eq: the pentagon of experiment 4 (chosen here); X1(0) = X_eq + U[-10, 10] (paper)",
       "r = (60, -45) (chosen here); exact distances; duration 10 (chosen here)"});
  const std::filesystem::path dir = options.out_dir / r.id;
  const FormationScenario s = formation_scenario(pentagon(), 0, 10.0);
  const FormationProblem problem = prepare_formation(s);
  SimulationOptions o = formation_options(10.0);
  o.converged_below = 0.0;  // the same number of steps for both groups
  const Eigen::MatrixXd x1 = formation_start(s, derive_seed(options.seed, {5}));
  const Eigen::Vector2d r_offset(60, -45);
  const Eigen::MatrixXd x2 = x1.colwise() + Eigen::VectorXd(r_offset);
  struct Positions : FormationObserver {
    std::vector<Eigen::MatrixXd> samples;
    void on_sample(double, const Eigen::MatrixXd& x, const Eigen::MatrixXd*, double) override {
      samples.push_back(x);
    }
  };
  Positions p1, p2;
  scenario::FormationCsvRecorder rec1(2, false), rec2(2, false);
  struct Both : FormationObserver {
    FormationObserver *a, *b;
    void on_sample(double t, const Eigen::MatrixXd& x, const Eigen::MatrixXd* e, double W) override {
      a->on_sample(t, x, e, W);
      b->on_sample(t, x, e, W);
    }
    void on_state_columns(double t, const Eigen::MatrixXd& columns) override {
      a->on_state_columns(t, columns);
      b->on_state_columns(t, columns);
    }
  };
  Both b1, b2;
  b1.a = &p1, b1.b = &rec1, b2.a = &p2, b2.b = &rec2;
  const FormationResult r1 = simulate_formation(problem, x1, o, options.seed, &b1);
  const FormationResult r2 = simulate_formation(problem, x2, o, options.seed, &b2);
  double worst = 0;
  for (std::size_t i = 0; i < std::min(p1.samples.size(), p2.samples.size()); ++i)
    worst = std::max(
        worst, ((p2.samples[i] - p1.samples[i]).colwise() - Eigen::VectorXd(r_offset)).cwiseAbs().maxCoeff());
  const double final_offset_error =
      ((r2.final_positions - r1.final_positions).colwise() - Eigen::VectorXd(r_offset)).cwiseAbs().maxCoeff();
  io::StagedOutput out(dir);
  out.write("trajectory_group1.csv", rec1.trajectory_csv());
  out.write("trajectory_group2.csv", rec2.trajectory_csv());
  out.write("metrics_group1.csv", rec1.metrics_csv());
  out.write("metrics_group2.csv", rec2.metrics_csv());
  out.commit();
  plot::Figure paths = plot::trajectory_figure(
      "trajectories", "Group 1 and its copy translated by r = (60, -45)", "trajectory_group1.csv", 5, false);
  plot::Figure copy = plot::trajectory_figure("", "", "trajectory_group2.csv", 5, false);
  for (auto& series : copy.series) series.title = "", paths.series.push_back(series);
  for (const FormationResult* g : {&r1, &r2})
    plot::add_formation_outline(paths, g->final_positions,
                                plot::fitted_target(problem.target_in_force(g->shape), g->alignment.rotation,
                                                    g->alignment.translation),
                                g == &r1);
  render_or_warn(paths, dir);
  plot::Figure w = plot::error_figure("formation_error", "W(X) of both groups (identical curves)",
                                      "metrics_group1.csv", "W", 0, true);
  plot::add_error_series(w, "metrics_group2.csv", "W", 0, "group 2 (translated)", plot::colour(3));
  w.series[0].title = "group 1";
  w.series[1].style = "points pt 6 ps 0.6 lc rgb '" + plot::colour(3) + "'";
  render_or_warn(w, dir);
  r.figures = {{r.id + "/trajectories.png", "Both groups' paths: the second is the first moved by r."},
               {r.id + "/formation_error.png", "W(X) of both groups over time: the curves coincide."}};
  r.numbers = {{"r", scenario::to_json(r_offset)},
               {"max_offset_error_any_step", worst},
               {"final_offset_error", final_offset_error},
               {"samples", p1.samples.size()},
               {"final_W_group1", r1.final_W},
               {"final_W_group2", r2.final_W}};
  r.agrees = worst < 1e-6 && p1.samples.size() == p2.samples.size();
  std::ostringstream f;
  f << "over " << p1.samples.size() << " recorded steps X2 - X1 - r stays within " << worst
    << " (rounding); final W " << r1.final_W << " and " << r2.final_W << ".";
  r.finding = f.str();
  return r;
}

std::vector<ReproduceSweep> reproduce_sweeps(const ReproduceOptions& options) {
  SweepSpec spec;
  spec.rotations_deg = inclusive_range(-360, 360, options.quick ? 10.0 : 5.0);
  spec.trials = options.quick ? 20 : 100;
  spec.threads = options.threads;
  spec.seed = derive_seed(options.seed, {6});
  const SimulationOptions o = formation_options(30.0);
  std::vector<ReproduceSweep> sweeps;
  for (std::size_t law = 0; law < 2; ++law) {
    const auto s = std::make_shared<const FormationScenario>(formation_scenario(square(), law, 0.1));
    const auto problem = std::make_shared<const FormationProblem>(prepare_formation(*s));
    ReproduceSweep sweep;
    sweep.name = "6-region-of-attraction/" + std::string(law_name(s->law));
    sweep.spec = spec;
    sweep.grid = sweep_grid(
        spec, [&](const SweepPoint& p) { return formation_sweep_prediction(*problem, *s, p, true); });
    sweep.trial = [problem, s, o](const SweepPoint& p, std::uint64_t seed) {
      return formation_trial(*problem, *s, o, p, true, false, seed);
    };
    sweeps.push_back(std::move(sweep));
  }
  return sweeps;
}

namespace {

// roa.csv: both laws' cells and, as a third series on the same grid, the homing bound the
// claim compares with (predicted_stable); then each law's own verdict.
std::string roa_table(const std::vector<SweepCell> (&laws)[2]) {
  std::vector<SweepCell> bound = laws[0];
  for (SweepCell& cell : bound) {
    cell.prediction =
        homing_bound_prediction(kAlpha * Eigen::MatrixXd::Identity(2, 2), cell.point.rotation_deg);
    cell.predicted_stable = cell.prediction == Verdict::stable;
  }
  using Field = io::RoaColumn::Field;
  return io::roa_csv({&laws[0], &laws[1], &bound},
                     {{"rotation_deg", Field::rotation_deg, 0},
                      {"trials", Field::trials, 0},
                      {"dc_diverged_fraction", Field::diverged_fraction, 0},
                      {"dc_converged", Field::converged, 0},
                      {"dc_diverged", Field::diverged, 0},
                      {"dc_undecided", Field::undecided, 0},
                      {"gradient_diverged_fraction", Field::diverged_fraction, 1},
                      {"gradient_converged", Field::converged, 1},
                      {"gradient_diverged", Field::diverged, 1},
                      {"gradient_undecided", Field::undecided, 1},
                      {"predicted_stable", Field::predicted_stable, 2},
                      {"dc_prediction", Field::prediction, 0},
                      {"gradient_prediction", Field::prediction, 1}});
}

// The diverged fraction against theta, the homing bound's unstable band shaded.
plot::Figure roa_figure(int trials) {
  plot::Figure f;
  f.name = "roa";
  f.title = "Diverged fraction against rotation theta, " + std::to_string(trials) + " trials per angle";
  f.xlabel = "rotation theta (degrees)";
  f.ylabel = "diverged fraction";
  f.preamble = {"set yrange [-0.02:1.05]", "set xtics 90"};
  // The exact band where C R^T = alpha R(theta)^T is not Hurwitz: alpha cos(theta) >= 0, i.e.
  // cos(theta) <= 0 for alpha < 0, edges at 90 + 180 k degrees (not interpolated between grid points).
  for (double lo = -270; lo < 360; lo += 360)
    f.preamble.push_back(
        "set object rectangle from " + io::format_number(std::max(-360.0, lo)) + ", graph 0 to " +
        io::format_number(std::min(360.0, lo + 180)) +
        ", graph 1 behind fillcolor rgb '#d62728' fillstyle transparent solid 0.25 noborder");
  // Zero-height boxes: only the key entry of the band drawn by the rectangles above.
  f.series = {{"roa.csv", "1:(0)", "homing bound: cos(theta) <= 0 (C R^T not Hurwitz)",
               "boxes fs transparent solid 0.25 noborder lc rgb '#d62728'", ""},
              {"roa.csv", "1:(column('dc_diverged_fraction'))", "distance-coupled",
               "linespoints pt 7 ps 0.5 lw 2 lc rgb '" + plot::colour(0) + "'", ""},
              {"roa.csv", "1:(column('gradient_diverged_fraction'))", "gradient baseline",
               "linespoints pt 5 ps 0.5 lw 2 lc rgb '" + plot::colour(2) + "'", ""}};
  return f;
}

}  // namespace

ExperimentResult formation_region_of_attraction(const ReproduceOptions& options) {
  const std::vector<ReproduceSweep> built =
      options.sweeps ? std::vector<ReproduceSweep>{} : reproduce_sweeps(options);
  const std::vector<ReproduceSweep>& sweeps = options.sweeps ? *options.sweeps : built;
  const int trials = sweeps[0].spec.trials;
  const double step = sweeps[0].spec.rotations_deg[1] - sweeps[0].spec.rotations_deg[0];
  ExperimentResult r = new_experiment(
      "6-region-of-attraction",
      "Region of attraction in rotation, p = 4 (fig:multi_rotation), and the gradient baseline",
      "The diverged fraction correlates with the homing bound: near 0 where cos(theta) > 0, high where "
      "cos(theta) < 0.",
      formation_parameters(),
      {"X_eq: 10 x 10 square centred on the origin (chosen here); X(0) = R(X_eq + U[-0.1, 0.1]) (paper)",
       "theta from -360 to 360 degrees every " + io::format_number(step) + " (grid chosen here), " +
           std::to_string(trials) + " trials per angle (paper: 100)",
       "duration 30 (chosen here); gradient law u_i = -k sum_j (|x_i - x_j|^2 - d*^2)(x_i - x_j), k = 0.05, "
       "complete graph, same starts (beyond the paper)"});
  const std::filesystem::path dir = options.out_dir / r.id;
  nlohmann::json numbers;
  std::vector<SweepCell> laws[2];
  for (std::size_t law = 0; law < 2; ++law)
    laws[law] = options.sweep_runner
                    ? options.sweep_runner(law, sweeps[law])
                    : run_scheduled_sweep(sweeps[law].spec, sweeps[law].grid, {}, sweeps[law].trial);
  double high_cos_diverged = 0, low_cos_diverged = 0, gradient_diverged = 0;
  int high_cos = 0, low_cos = 0;
  const std::string csv = roa_table(laws);
  for (std::size_t i = 0; i < laws[0].size(); ++i) {
    const SweepCell &dc = laws[0][i], &gr = laws[1][i];
    const double c = std::cos(dc.point.rotation_deg * std::numbers::pi / 180);
    if (c > 0.3) high_cos_diverged += dc.diverged_fraction(), ++high_cos;
    if (c < -0.3) low_cos_diverged += dc.diverged_fraction(), ++low_cos;
    gradient_diverged = std::max(gradient_diverged, gr.diverged_fraction());
  }
  io::StagedOutput out(dir);
  out.write("roa.csv", csv);
  out.commit();
  plot::Figure f = roa_figure(trials);
  render_or_warn(f, dir);
  r.figures = {
      {r.id + "/roa.png",
       "Fraction of runs that diverge at each rotation, with the homing bound's unstable band shaded."}};
  const double mean_high = high_cos ? high_cos_diverged / high_cos : 0,
               mean_low = low_cos ? low_cos_diverged / low_cos : 0;
  r.numbers = {{"trials_per_angle", trials},
               {"angles", laws[0].size()},
               {"mean_diverged_fraction_cos_above_0.3", mean_high},
               {"mean_diverged_fraction_cos_below_-0.3", mean_low},
               {"gradient_max_diverged_fraction", gradient_diverged}};
  // "High" read as a clear majority: about a fifth of the starts still converge where cos(theta) < 0.
  r.agrees = mean_high < 0.05 && mean_low > 0.5;
  std::ostringstream text;
  text << "distance-coupled: mean diverged fraction " << mean_high << " where cos(theta) > 0.3 and "
       << mean_low << " where cos(theta) < -0.3; the gradient law, blind to rotation, diverges at most "
       << gradient_diverged << " of the time at any angle.";
  r.finding = text.str();
  return r;
}

}  // namespace dcoupling::experiments
