// Beyond the paper: a formation change (formation_schedule of two shapes), the
// distance-coupled law (eq:formation_control) against the gradient law from the same start.
#include <cmath>
#include <sstream>

#include "dcoupling/experiments/reproduce.hpp"
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/plot/figures.hpp"
#include "dcoupling/scenario/formation_output.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "experiment_support.hpp"

namespace dcoupling::experiments {
namespace {

// Chosen here: a pentagon about 10 across, then a triangle with one agent at an edge's
// midpoint and one inside (five agents, never collinear, so both shapes are valid anchor sets).
Eigen::MatrixXd change_first_shape() {
  Eigen::MatrixXd x(2, 5);
  x << 0, 7.5, 10, 3.75, -2.5, 0, 0, 6.25, 10, 6.25;
  return x;
}

Eigen::MatrixXd change_second_shape() {
  Eigen::MatrixXd x(2, 5);
  x << 0, 10, 5, 5, 7.5, 0, 0, 8.75, 2.9, 4.375;
  return x;
}

constexpr double kChangeSwitchTime = 10.0;
constexpr double kChangeWithinW = 1e-3;  // both laws must end below this W to the second shape

struct ChangeRun {
  FormationResult result;
  double W_after_switch = 0.0;   ///< W to the second shape at the switch (what the laws must remove)
  double W_before_switch = 0.0;  ///< W to the first shape just before it
  std::string trajectory, metrics;
};

// Records W at the switch (the simulator measures to the shape in force) besides the CSV rows.
class ChangeObserver : public FormationObserver {
 public:
  ChangeObserver(ChangeRun& run, scenario::FormationCsvRecorder& csv, double dt)
      : run_(run), csv_(csv), dt_(dt) {}
  void on_sample(double t, const Eigen::MatrixXd& positions, const Eigen::MatrixXd* estimates,
                 double W) override {
    if (std::abs(t - (kChangeSwitchTime - dt_)) < 0.5 * dt_) run_.W_before_switch = W;
    if (std::abs(t - kChangeSwitchTime) < 0.5 * dt_) run_.W_after_switch = W;
    csv_.on_sample(t, positions, estimates, W);
  }

 private:
  ChangeRun& run_;
  scenario::FormationCsvRecorder& csv_;
  double dt_;
};

ChangeRun run_change(const FormationLawParameters& law, const SimulationOptions& options,
                     std::uint64_t seed) {
  FormationScenario s;
  s.schedule = {{0.0, change_first_shape()}, {kChangeSwitchTime, change_second_shape()}};
  s.formation = change_second_shape();
  s.law = law;
  s.start.perturbation = 3.0;
  s.noise = NoiseModel::exact();
  const FormationProblem problem = prepare_formation(s);
  ChangeRun run;
  scenario::FormationCsvRecorder csv(2, problem.has_estimates());
  ChangeObserver observer(run, csv, options.dt);
  // The same X(0) for both laws: formation_start depends on the seed alone.
  run.result = simulate_formation(problem, formation_start(s, seed), options, seed, &observer);
  run.trajectory = csv.trajectory_csv();
  run.metrics = csv.metrics_csv();
  return run;
}

ExperimentResult describe_change() {
  return new_experiment(
      "11-formation-change",
      "Beyond the paper: a formation change (formation_schedule: pentagon, then a triangle at t = 10)",
      "Beyond the paper (no claim there): after the switch, both laws take the group to the second shape; W "
      "is "
      "measured to the shape in force.",
      {"C = alpha I with alpha = -5 (paper); pairs: all (paper); gradient law k = 0.05, complete graph "
       "(chosen here)",
       "integrator: explicit Euler, dt = 0.01 (chosen here)"},
      {"shapes: pentagon (0,0), (7.5,0), (10,6.25), (3.75,10), (-2.5,6.25) until t = 10, then the triangle "
       "(0,0), (10,0), (5,8.75) with agents at (5,2.9) and (7.5,4.375) (chosen here)",
       "X(0) = first shape + U[-3, 3], the same for both laws (chosen here); exact distances; duration 30",
       "agrees when both laws end converged (W < 1e-6, counted only once the last shape is in force) with W "
       "< " +
           std::to_string(kChangeWithinW) + " to the second shape"});
}

// Both runs' CSVs and schedule.csv (the two shapes and when each starts), staged and swapped in.
void write_change_data(const std::filesystem::path& dir, const ChangeRun& dc, const ChangeRun& gradient) {
  io::StagedOutput out(dir);
  out.write("trajectory_distance_coupled.csv", dc.trajectory);
  out.write("trajectory_gradient.csv", gradient.trajectory);
  out.write("metrics_distance_coupled.csv", dc.metrics);
  out.write("metrics_gradient.csv", gradient.metrics);
  std::ostringstream shapes;
  shapes << "shape,t,agent,x,y\n";
  for (int i = 0; i < 2; ++i) {
    const Eigen::MatrixXd x = i == 0 ? change_first_shape() : change_second_shape();
    for (Eigen::Index k = 0; k < x.cols(); ++k)
      shapes << i << "," << (i == 0 ? 0.0 : kChangeSwitchTime) << "," << k << "," << x(0, k) << "," << x(1, k)
             << "\n";
  }
  out.write("schedule.csv", shapes.str());
  out.commit();
}

void render_change_figures(const std::filesystem::path& dir, const ChangeRun& dc, const ChangeRun& gradient) {
  const std::string switch_line = "set arrow from " + std::to_string(kChangeSwitchTime) + ", graph 0 to " +
                                  std::to_string(kChangeSwitchTime) + ", graph 1 nohead dt 2 lc rgb 'gray40'";
  plot::Figure w =
      plot::error_figure("formation_error", "W(t) to the shape in force (switch at t = 10, dashed)",
                         "metrics_distance_coupled.csv", "W", 0, true);
  w.series.clear();
  plot::add_error_series(w, "metrics_distance_coupled.csv", "W", 0, "distance-coupled", "#1f77b4");
  plot::add_error_series(w, "metrics_gradient.csv", "W", 0, "gradient", "#d62728");
  w.preamble.push_back(switch_line);
  render_or_warn(w, dir);
  // Each law's paths with the shape in force at the end fitted onto where the agents stopped.
  const auto paths = [&](const std::string& name, const std::string& title, const std::string& csv,
                         const FormationResult& result) {
    plot::Figure f = plot::trajectory_figure(name, title, csv, 5, false);
    plot::add_formation_outline(
        f, result.final_positions,
        plot::fitted_target(change_second_shape(), result.alignment.rotation, result.alignment.translation));
    render_or_warn(f, dir);
  };
  paths("paths_distance_coupled", "Distance-coupled: paths through the change",
        "trajectory_distance_coupled.csv", dc.result);
  paths("paths_gradient", "Gradient law: paths through the change", "trajectory_gradient.csv",
        gradient.result);
}

nlohmann::json change_numbers(const ChangeRun& run) {
  return nlohmann::json{{"status", std::string(to_string(run.result.status))},
                        {"time", run.result.time},
                        {"initial_W", run.result.initial_W},
                        {"W_before_switch", run.W_before_switch},
                        {"W_after_switch", run.W_after_switch},
                        {"final_W", run.result.final_W},
                        {"shape_in_force", run.result.shape}};
}

}  // namespace

ExperimentResult formation_change(const ReproduceOptions& options) {
  ExperimentResult r = describe_change();
  const std::filesystem::path dir = options.out_dir / r.id;
  SimulationOptions o;
  o.dt = 0.01;
  o.duration = 30.0;
  o.converged_below = 1e-6;
  o.diverged_above = 1e6;
  const std::uint64_t seed = derive_seed(options.seed, {9});
  const auto laws = compared_laws(0.05);
  const ChangeRun dc = run_change(laws[0], o, seed);
  const ChangeRun gradient = run_change(laws[1], o, seed);
  write_change_data(dir, dc, gradient);
  render_change_figures(dir, dc, gradient);
  r.figures = {{r.id + "/paths_distance_coupled.png",
                "Paths of the five agents under the distance-coupled law: the pentagon, then the triangle."},
               {r.id + "/paths_gradient.png", "The same start under the gradient law."},
               {r.id + "/formation_error.png",
                "W(t) to the shape in force for both laws (log scale); it jumps at the switch (dashed)."}};
  r.numbers = {{"switch_time", kChangeSwitchTime},
               {"distance_coupled", change_numbers(dc)},
               {"gradient", change_numbers(gradient)}};
  auto ok = [](const ChangeRun& run) {
    return run.result.status == RunStatus::converged && run.result.shape == 1 &&
           run.result.final_W < kChangeWithinW && run.W_after_switch > 1.0;
  };
  r.agrees = ok(dc) && ok(gradient);
  std::ostringstream f;
  f << "at the switch W to the new shape is " << dc.W_after_switch << "; the distance-coupled law ends "
    << to_string(dc.result.status) << " at t = " << dc.result.time << " with W = " << dc.result.final_W
    << ", the gradient law " << to_string(gradient.result.status) << " at t = " << gradient.result.time
    << " with W = " << gradient.result.final_W << ".";
  r.finding = f.str();
  return r;
}

}  // namespace dcoupling::experiments
