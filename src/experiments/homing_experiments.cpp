// Experiments 1-3 of the paper (§ homing results) and the steady-state error study.
#include <cmath>
#include <numbers>
#include <sstream>

#include "dcoupling/experiments/reproduce.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/plot/figures.hpp"
#include "dcoupling/scenario/detail/summary_json.hpp"
#include "dcoupling/scenario/homing_output.hpp"
#include "dcoupling/sim/homing_scenario.hpp"
#include "dcoupling/studies/parallel.hpp"
#include "experiment_support.hpp"

namespace dcoupling::experiments {
namespace {

constexpr double kDt = 0.01;  // chosen here

// Chosen here: three anchors around the origin, agents started on a ring of radius ~10.
Eigen::MatrixXd paper_anchors() {
  Eigen::MatrixXd a(2, 3);
  a << -5, 5, 0, -5, -5, 5;
  return a;
}

Eigen::MatrixXd ring_starts() {
  Eigen::MatrixXd s(2, 4);
  s << 8, -7, -6, 9, 6, 5, -8, -4;
  return s;
}

HomingScenario base_scenario(const Eigen::MatrixXd& starts) {
  HomingScenario s;
  s.believed_anchors = paper_anchors();
  s.world_T_anchor = AffineTransform::identity(2);
  s.gain = kAlpha * Eigen::MatrixXd::Identity(2, 2);
  s.starts = starts;
  s.targets = Eigen::MatrixXd::Zero(2, starts.cols());
  return s;
}

SimulationOptions homing_options(double duration) {
  SimulationOptions o;
  o.dt = kDt;
  o.duration = duration;
  o.converged_below = 0.0;  // run the whole duration so V(t) shows the floor
  o.diverged_above = 1e6;
  return o;
}

struct HomingRun {
  PreparedHoming prepared;
  HomingResult result;
  scenario::HomingCsvRecorder recorder{2};
};

std::unique_ptr<HomingRun> run_homing(const HomingScenario& s, const SimulationOptions& o,
                                      std::uint64_t seed) {
  auto run = std::unique_ptr<HomingRun>(new HomingRun{prepare_homing(s), {}, scenario::HomingCsvRecorder(2)});
  run->result = simulate_homing(run->prepared.problem, run->prepared.agents, o, seed, &run->recorder);
  return run;
}

std::vector<std::string> common_parameters() {
  return {"anchors (chosen here): (-5,-5), (5,-5), (0,5)", "C = alpha I with alpha = -5 (paper)",
          "integrator: explicit Euler, dt = 0.01 (chosen here)", "pairs: all (paper)"};
}

}  // namespace

ExperimentResult homing_with_noise(const ReproduceOptions& options) {
  ExperimentResult r = new_experiment(
      "1-homing-noise", "Homing with measurement noise (fig:single_homing)",
      "With eps = 0 the estimate equals the true position and V -> 0; with eps = 1 and 2.5 the agents still "
      "converge to a neighbourhood of x_eq.",
      common_parameters(),
      {"x_eq = origin (paper); 4 agents from (8,6), (-7,5), (-6,-8), (9,-4) (chosen here)",
       "noise d_i + U[-eps, eps], eps in {0, 1, 2.5} (paper); duration 4 (chosen here)"});
  const std::filesystem::path dir = options.out_dir / r.id;
  io::StagedOutput out(dir);
  plot::Figure v_figure =
      plot::error_figure("lyapunov", "V(t) = |x - x_eq|^2 for eps = 0, 1, 2.5", "", "V", 0, true);
  v_figure.series.clear();
  std::vector<std::string> trajectory_names;
  bool eps0_exact = true, eps0_converged = true, noisy_bounded = true;
  nlohmann::json numbers;
  const double eps_values[] = {0.0, 1.0, 2.5};
  for (int e = 0; e < 3; ++e) {
    const double eps = eps_values[e];
    HomingScenario s = base_scenario(ring_starts());
    s.noise = NoiseModel::uniform(eps);
    const auto run =
        run_homing(s, homing_options(4.0), derive_seed(options.seed, {1, static_cast<std::uint64_t>(e)}));
    const std::string tag = eps == 0 ? "0" : eps == 1 ? "1" : "2.5";
    out.write("trajectory_eps" + tag + ".csv", run->recorder.trajectory_csv());
    out.write("metrics_eps" + tag + ".csv", run->recorder.metrics_csv());
    double worst_final_distance = 0, max_estimate_error = 0;
    for (const auto& a : run->result.agents)
      worst_final_distance = std::max(worst_final_distance, std::sqrt(a.final_V));
    for (const auto& samples : run->recorder.samples())
      for (const scenario::HomingSample& sample : samples) {
        double sq = 0;
        for (Eigen::Index i = 0; i < sample.position.size(); ++i)
          sq += (sample.position[i] - sample.estimate[i]) * (sample.position[i] - sample.estimate[i]);
        max_estimate_error = std::max(max_estimate_error, std::sqrt(sq));
      }
    numbers["eps_" + tag] = {{"worst_final_distance", worst_final_distance},
                             {"max_estimate_error", max_estimate_error},
                             {"initial_V_max", 100.0}};
    if (eps == 0) {
      eps0_exact = max_estimate_error < 1e-9;
      eps0_converged = worst_final_distance < 1e-6;
    } else {
      // A neighbourhood a few eps wide (the estimate error is O(eps * |x - a| / |A|)).
      noisy_bounded = noisy_bounded && worst_final_distance < 3.0 * eps;
    }
    plot::add_error_series(v_figure, "metrics_eps" + tag + ".csv", "V", 4, "eps = " + tag, plot::colour(e));
    trajectory_names.push_back("trajectories_eps" + tag);
  }
  out.commit();
  render_or_warn(v_figure, dir);
  for (int e = 0; e < 3; ++e) {
    const std::string tag = e == 0 ? "0" : e == 1 ? "1" : "2.5";
    render_or_warn(
        plot::trajectory_figure(trajectory_names[e], "Homing, eps = " + tag + ": true paths and estimates",
                                "trajectory_eps" + tag + ".csv", 4, true),
        dir);
    r.figures.push_back(
        {r.id + "/" + trajectory_names[e] + ".png",
         "True paths (lines) and the distance-coupled estimates (dots) with eps = " + tag + "."});
  }
  r.figures.push_back({r.id + "/lyapunov.png", "V(t) on a log scale for every agent and noise level."});
  r.numbers = numbers;
  r.agrees = eps0_exact && eps0_converged && noisy_bounded;
  std::ostringstream f;
  f << "eps = 0: estimate error " << numbers["eps_0"]["max_estimate_error"].get<double>()
    << ", final |x - x_eq| " << numbers["eps_0"]["worst_final_distance"].get<double>()
    << "; eps = 1: final |x - x_eq| <= " << numbers["eps_1"]["worst_final_distance"].get<double>()
    << "; eps = 2.5: <= " << numbers["eps_2.5"]["worst_final_distance"].get<double>() << ".";
  r.finding = f.str();
  return r;
}

ExperimentResult homing_rotated_translated(const ReproduceOptions& options) {
  ExperimentResult r = new_experiment(
      "2-rotated-translated",
      "Anchors rotated by pi/4 and translated, policy not updated (fig:single_offset_spin)",
      "theta = pi/4: the agents converge (to R x_eq + r); translations r with x(0) = x_eq move the agent to "
      "x_eq + r.",
      common_parameters(),
      {"rotation theta = pi/4 with starts around the origin (paper); x_eq = origin",
       "translations r in {(3,0), (0,-4), (-2.5,2.5)} with x(0) = x_eq = origin (chosen here)",
       "no noise; duration 8 for the rotation (it converges at rate alpha cos(theta)), 4 for the "
       "translations (chosen here)"});
  const std::filesystem::path dir = options.out_dir / r.id;
  io::StagedOutput out(dir);

  HomingScenario rotated = base_scenario(ring_starts());
  rotated.world_T_anchor.linear = rotation_2d(45);
  const auto spin = run_homing(rotated, homing_options(8.0), options.seed);
  out.write("trajectory_rotation.csv", spin->recorder.trajectory_csv());
  out.write("metrics_rotation.csv", spin->recorder.metrics_csv());
  double spin_worst = 0;
  for (const auto& a : spin->result.agents) spin_worst = std::max(spin_worst, std::sqrt(a.final_V));

  const Eigen::Vector2d translations[] = {{3, 0}, {0, -4}, {-2.5, 2.5}};
  std::string translation_csv = "t,agent,x,y,est_x,est_y\n";
  nlohmann::json moved = nlohmann::json::array();
  double translation_worst = 0;
  for (int k = 0; k < 3; ++k) {
    HomingScenario s = base_scenario(Eigen::Vector2d::Zero());
    s.world_T_anchor.translation = translations[k];
    const auto run = run_homing(s, homing_options(4.0), options.seed);
    const Eigen::VectorXd final = run->result.agents[0].final_position;
    translation_worst = std::max(translation_worst, (final - translations[k]).norm());
    moved.push_back({{"r", scenario::to_json(translations[k])}, {"final", scenario::to_json(final)}});
    translation_csv += run->recorder.trajectory_rows(k);
  }
  out.write("trajectory_translations.csv", translation_csv);
  out.commit();
  render_or_warn(plot::trajectory_figure("rotation", "Anchors rotated by pi/4: paths and estimates",
                                         "trajectory_rotation.csv", 4, true),
                 dir);
  render_or_warn(plot::error_figure("rotation_lyapunov", "V(t) with anchors rotated by pi/4",
                                    "metrics_rotation.csv", "V", 4, true),
                 dir);
  render_or_warn(
      plot::trajectory_figure("translations", "Anchors translated by r, x(0) = x_eq: x -> x_eq + r",
                              "trajectory_translations.csv", 3, false),
      dir);
  r.figures = {
      {r.id + "/rotation.png",
       "Paths and estimates with the anchors rotated by pi/4; every agent converges."},
      {r.id + "/rotation_lyapunov.png", "V(t) = |x - x*|^2 for the rotated case, x* = R x_eq + r."},
      {r.id + "/translations.png", "From x(0) = x_eq the agent moves to x_eq + r for each translation r."}};
  r.numbers = {{"rotation_worst_final_distance", spin_worst},
               {"rotation_status", std::string(to_string(spin->result.status))},
               {"translations", moved},
               {"translation_worst_error", translation_worst}};
  r.agrees = spin_worst < 1e-6 && translation_worst < 1e-6;
  std::ostringstream f;
  f << "theta = pi/4: all 4 agents within " << spin_worst
    << " of R x_eq + r at t = 8; translations: final x - (x_eq + r) <= " << translation_worst << ".";
  r.finding = f.str();
  return r;
}

ExperimentResult homing_instability(const ReproduceOptions& options) {
  ExperimentResult r = new_experiment(
      "3-instability", "Anchors rotated by 3 pi/4: the controller diverges (fig:single_break)",
      "theta = 3 pi/4 lies outside cos(theta) > 0, so the agent diverges.", common_parameters(),
      {"theta = 3 pi/4 (paper); start (1, 1), x_eq = origin, no noise (chosen here)",
       "stop when |x| > 1e6; duration 10 (chosen here)"});
  const std::filesystem::path dir = options.out_dir / r.id;
  io::StagedOutput out(dir);
  HomingScenario s = base_scenario(Eigen::Vector2d(1, 1));
  s.world_T_anchor.linear = rotation_2d(135);
  const auto run = run_homing(s, homing_options(10.0), options.seed);
  out.write("trajectory.csv", run->recorder.trajectory_csv());
  out.write("metrics.csv", run->recorder.metrics_csv());
  out.commit();
  render_or_warn(plot::trajectory_figure("trajectory", "Anchors rotated by 3 pi/4: the agent spirals out",
                                         "trajectory.csv", 1, false),
                 dir);
  render_or_warn(
      plot::error_figure("lyapunov", "V(t) with anchors rotated by 3 pi/4", "metrics.csv", "V", 1, true),
      dir);
  r.figures = {{r.id + "/trajectory.png", "The agent's path spirals away from x_eq."},
               {r.id + "/lyapunov.png", "V(t) grows exponentially until the divergence threshold."}};
  const double growth = kAlpha * std::cos(3 * std::numbers::pi / 4);  // real part of the eigenvalues
  r.numbers = {{"status", std::string(to_string(run->result.status))},
               {"diverged_at", run->result.time},
               {"predicted_stable", run->prepared.prediction.stable},
               {"predicted_growth_rate", growth}};
  r.agrees = run->result.status == RunStatus::diverged && !run->prepared.prediction.stable;
  std::ostringstream f;
  f << "status " << to_string(run->result.status) << " at t = " << run->result.time
    << " (|x| > 1e6); predicted eigenvalue real part alpha cos(theta) = +" << growth << ".";
  r.finding = f.str();
  return r;
}

ExperimentResult homing_steady_state_error(const ReproduceOptions& options) {
  const int trials = options.quick ? 8 : 32;
  ExperimentResult r = new_experiment(
      "7-steady-state-error",
      "Beyond the paper: homing steady-state error against eps, uniform and Gaussian noise",
      "Not in the paper. The steady-state error should grow linearly with the noise magnitude.",
      common_parameters(),
      {"eps in 0, 0.25, ..., 2.5; uniform U[-eps, eps] and Gaussian N(0, eps^2) (chosen here)",
       "start at x_eq = origin, so only noise moves the agent; RMS of |x - x_eq| over t in [1, 4], " +
           std::to_string(trials) + " seeded trials per point (chosen here)"});
  const std::filesystem::path dir = options.out_dir / r.id;
  std::vector<double> eps_values;
  for (int i = 0; i <= 10; ++i) eps_values.push_back(0.25 * i);
  const std::size_t tasks = eps_values.size() * 2 * static_cast<std::size_t>(trials);
  std::vector<double> rms(tasks, 0.0);
  parallel_for(tasks, options.threads, [&](std::size_t task, int) {
    const std::size_t e = task / (2 * trials), model = (task / trials) % 2, t = task % trials;
    HomingScenario s = base_scenario(Eigen::Vector2d::Zero());
    s.noise = model == 0 ? NoiseModel::uniform(eps_values[e]) : NoiseModel::gaussian(eps_values[e]);
    const PreparedHoming prepared = prepare_homing(s);
    struct Tail : HomingObserver {
      double sum = 0;
      int count = 0;
      void on_sample(double time, int, const Eigen::VectorXd&, const Eigen::VectorXd&, double V) override {
        if (time >= 1.0) sum += V, ++count;
      }
    } tail;
    simulate_homing(prepared.problem, prepared.agents, homing_options(4.0),
                    derive_seed(options.seed, {7, e, model, t}), &tail);
    rms[task] = std::sqrt(tail.sum / std::max(tail.count, 1));
  });
  std::string csv = "eps,uniform_rms,gaussian_rms\n";
  nlohmann::json table = nlohmann::json::array();
  std::vector<double> uniform_mean, gaussian_mean;
  for (std::size_t e = 0; e < eps_values.size(); ++e) {
    double sums[2] = {0, 0};
    for (int model = 0; model < 2; ++model)
      for (int t = 0; t < trials; ++t) sums[model] += rms[(e * 2 + model) * trials + t];
    uniform_mean.push_back(sums[0] / trials);
    gaussian_mean.push_back(sums[1] / trials);
    io::append_number(csv, eps_values[e]);
    csv += ',';
    io::append_number(csv, uniform_mean.back());
    csv += ',';
    io::append_number(csv, gaussian_mean.back());
    csv += '\n';
    table.push_back({{"eps", eps_values[e]},
                     {"uniform_rms", uniform_mean.back()},
                     {"gaussian_rms", gaussian_mean.back()}});
  }
  io::StagedOutput out(dir);
  out.write("steady_state_error.csv", csv);
  out.commit();
  plot::Figure f;
  f.name = "steady_state_error";
  f.title = "Homing steady-state RMS error against noise magnitude";
  f.xlabel = "eps (uniform half-width; Gaussian sigma)";
  f.ylabel = "RMS |x - x_eq| over t in [1, 4]";
  f.series = {{"steady_state_error.csv", "1:2", "uniform U[-eps, eps]",
               "linespoints pt 7 lw 2 lc rgb '" + plot::colour(0) + "'", ""},
              {"steady_state_error.csv", "1:3", "Gaussian N(0, eps^2)",
               "linespoints pt 5 lw 2 lc rgb '" + plot::colour(1) + "'", ""}};
  render_or_warn(f, dir);
  r.figures = {
      {r.id + "/steady_state_error.png", "RMS steady-state error against eps for both noise models."}};
  // Gaussian with sigma = eps has sqrt(3) times the uniform's standard deviation.
  const double ratio = gaussian_mean.back() / uniform_mean.back();
  r.numbers = {{"table", table}, {"gaussian_over_uniform_at_2.5", ratio}, {"trials", trials}};
  const bool monotone =
      uniform_mean[10] > uniform_mean[5] && uniform_mean[5] > uniform_mean[1] && uniform_mean[0] < 1e-9;
  r.agrees = monotone;
  std::ostringstream text;
  text << "RMS error at eps = 2.5: uniform " << uniform_mean.back() << ", Gaussian " << gaussian_mean.back()
       << " (ratio " << ratio
       << "; sqrt(3) = 1.73 is the ratio of their standard deviations); zero at eps = 0.";
  r.finding = text.str();
  return r;
}

}  // namespace dcoupling::experiments

namespace dcoupling::experiments {

namespace {

// Every (period, delay) point simulated noise-free from the ring starts: converged[task] 1 or 0,
// and predicted[task] the lifted loop's verdict (1 stable, 2 marginal, 0 not), task = i delays + d.
void simulate_sampled_grid(const std::vector<double>& period_values, int delays,
                           const ReproduceOptions& options, std::vector<int>& converged,
                           std::vector<int>& predicted) {
  const std::size_t tasks = period_values.size() * static_cast<std::size_t>(delays);
  converged.assign(tasks, 0);
  predicted.assign(tasks, 0);
  parallel_for(tasks, options.threads, [&](std::size_t task, int) {
    const std::size_t i = task / delays;
    const int d = static_cast<int>(task % delays);
    HomingScenario s = base_scenario(ring_starts());
    s.control = {period_values[i], d};
    const PreparedHoming prepared = prepare_homing(s);
    // The simulator's own verdict: converged when V and the held and queued commands are
    // below converged_below at a sample instant (simulate_homing).
    SimulationOptions o = homing_options(200.0);
    o.converged_below = SimulationOptions{}.converged_below;
    const HomingResult result = simulate_homing(prepared.problem, prepared.agents, o, options.seed);
    converged[task] = result.status == RunStatus::converged ? 1 : 0;
    const Verdict v = prepared.prediction.sampled->verdict;
    predicted[task] = v == Verdict::stable ? 1 : v == Verdict::marginal ? 2 : 0;
  });
}

plot::Figure sampled_region_figure(int delays) {
  plot::Figure f;
  f.name = "sampled_region";
  f.title = "Homing with sampled-data control: simulated outcome and predicted boundary";
  f.xlabel = "control.delay d (periods)";
  f.ylabel = "control.period T (s)";
  f.preamble = {"set datafile separator ','", "set xrange [-0.5:" + std::to_string(delays) + "]"};
  f.series = {{"sampled_region.csv", "2:1", "converging",
               "points pt 7 ps 0.8 lc rgb '" + plot::colour(0) + "'", "$3==1"},
              {"sampled_region.csv", "2:1", "not converging", "points pt 6 ps 0.8 lc rgb '#d62728'", "$3==0"},
              {"predicted_boundary.csv", "1:2", "predicted largest stable period",
               "linespoints pt 5 lw 2 lc rgb '#333333'", ""}};
  return f;
}

}  // namespace

// Beyond the paper: sampled-data control with delay. Every grid point (period T, delay d)
// is simulated noise-free from the ring starts with the command sampled every T and applied
// d periods late; the run converges or diverges, and the lifted loop's Schur test
// (analysis/sampled_loop.hpp) predicts which. With C T^T = alpha I the boundary is
// T |alpha| = 2 sin(pi / (2 (2 d + 1))).
ExperimentResult homing_sampled_region(const ReproduceOptions& options) {
  const int periods = options.quick ? 16 : 40, delays = 5;
  const double largest_period = 0.48;
  ExperimentResult r = new_experiment(
      "8-sampled-data-region",
      "Beyond the paper: homing region of attraction in control period and delay, against the predicted "
      "boundary",
      "Not in the paper (its controller is continuous). The sampled-data loop with zero-order hold converges "
      "exactly where its lifted matrix is Schur stable: below the predicted largest stable period for each "
      "delay.",
      common_parameters(),
      {"control.period T = 0.01 .. 0.48 s on the dt grid, " + std::to_string(periods) +
           " values; control.delay d = 0 .. 4 periods (chosen here)",
       "noise-free, the 4 ring starts, duration 200 s; converging: every agent converged (V plus the held "
       "and queued commands below 1e-9 at a sample instant) within it; points predicted marginal (|z| = 1 "
       "to rounding) are not counted (chosen here)"});
  const std::filesystem::path dir = options.out_dir / r.id;
  std::vector<double> period_values;
  for (int i = 0; i < periods; ++i) {
    const double steps = std::round(1.0 + (largest_period / kDt - 1.0) * i / (periods - 1));
    period_values.push_back(steps * kDt);
  }
  const std::size_t tasks = period_values.size() * static_cast<std::size_t>(delays);
  std::vector<int> converged, predicted;
  simulate_sampled_grid(period_values, delays, options, converged, predicted);
  std::string grid = "period,delay,converged,predicted_stable\n", boundary = "delay,largest_stable_period\n";
  int agree = 0, marginal = 0;
  for (std::size_t task = 0; task < tasks; ++task) {
    io::append_number(grid, period_values[task / delays]);
    grid += "," + std::to_string(task % delays) + "," + std::to_string(converged[task]) + "," +
            std::to_string(predicted[task]) + "\n";
    if (predicted[task] == 2)
      ++marginal;
    else
      agree += converged[task] == predicted[task];
  }
  nlohmann::json bounds = nlohmann::json::array();
  for (int d = 0; d < delays; ++d) {
    HomingScenario s = base_scenario(ring_starts());
    s.control = {kDt, d};
    const double T = prepare_homing(s).prediction.sampled->largest_stable_period;
    boundary += std::to_string(d) + ",";
    io::append_number(boundary, T);
    boundary += "\n";
    bounds.push_back({{"delay", d}, {"largest_stable_period", T}});
  }
  io::StagedOutput out(dir);
  out.write("sampled_region.csv", grid);
  out.write("predicted_boundary.csv", boundary);
  out.commit();
  const plot::Figure f = sampled_region_figure(delays);
  render_or_warn(f, dir);
  r.figures = {
      {r.id + "/sampled_region.png",
       "Each grid point (delay, period) simulated: filled when every agent converged, open when not; "
       "the line is the "
       "lifted loop's largest stable period for that delay."}};
  r.numbers = {{"grid_points", tasks}, {"marginal", marginal}, {"agreeing", agree}, {"boundary", bounds}};
  r.agrees = agree == static_cast<int>(tasks) - marginal;
  std::ostringstream text;
  text
      << agree << " of " << tasks - static_cast<std::size_t>(marginal) << " (period, delay) points ("
      << marginal
      << " on the predicted boundary itself set aside) agree with the Schur test of the lifted sampled loop; "
      << "largest stable period " << bounds[0]["largest_stable_period"].get<double>() << " s without delay, "
      << bounds[1]["largest_stable_period"].get<double>()
      << " s with one period of delay (|alpha| T < 2 and < 1).";
  r.finding = text.str();
  return r;
}

}  // namespace dcoupling::experiments
