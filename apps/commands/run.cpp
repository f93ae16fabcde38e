// `dcoupling run SCENARIO.yaml [--out DIR]`: the simulation, streamed into trajectory.csv,
// metrics.csv and summary.json (and the figures), one transaction in the output folder.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <optional>

#include "command.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/plot/figures.hpp"
#include "dcoupling/scenario/detail/summary_json.hpp"
#include "dcoupling/scenario/formation_output.hpp"
#include "dcoupling/scenario/homing_output.hpp"
#include "dcoupling/scenario/scenario.hpp"
#include "prediction_warnings.hpp"
#include "run_progress.hpp"

namespace dcoupling::cli {
namespace {

struct RunArgs {
  std::string out_dir;
  plot::FigureFormats formats;
  bool wait = false;
};

std::string default_out_dir(const std::string& scenario_path) {
  return (std::filesystem::path("out") / scenario_stem(scenario_path)).string();
}

// Before a run whose CSVs would pass 1 GB, say so (and how to thin them).
// Also refuses a run whose CSVs would not fit in the folder's free space, before the first step.
void warn_large_output(const io::OutputFolder& folder, const SimulationOptions& sim, std::int64_t agents,
                       int trajectory_columns, int metrics_columns, std::int64_t metrics_rows) {
  const std::int64_t samples = sim.step_count() / sim.record_every + 2;
  const double bytes =
      scenario::estimated_csv_bytes(samples, agents, trajectory_columns, metrics_columns, metrics_rows);
  folder.require_space(bytes, "this run's trajectory.csv and metrics.csv");
  if (bytes < 1e9) return;
  std::cerr << "note: this run writes about " << std::setprecision(3) << bytes / 1e9
            << " GB of trajectory.csv and "
            << "metrics.csv (" << samples << " recorded steps x " << agents << " agents); "
            << "set simulation.record_every to record every k-th step\n";
}

void draw(plot::Renderer& renderer, const std::string& out_dir, const plot::Figure& figure) {
  renderer.render(figure, out_dir);
}

// A full disk stops the run at the first failed write, saying when.
void check_writes(const io::StagedOutput& out, double t) {
  try {
    out.check_writes();
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(std::string(e.what()) + " at t = " + io::format_number(io::rounded_time(t)) +
                             "; the run stopped there and the folder is unchanged");
  }
}

// safety: the minimum pairwise distance over time, streamed to safety.csv (t,min_distance)
// and kept for the figure with the contact distance 2 radius drawn.
class MinDistanceRecord {
 public:
  MinDistanceRecord(io::StagedOutput& out, const std::optional<SafetySettings>& safety) : values_(1, 2) {
    if (!safety) return;
    radius_ = safety->filter.radius;
    csv_ = &out.open("safety.csv");
    *csv_ << "t,min_distance\n";
  }
  void add(double t, double d) {
    if (!csv_) return;
    std::string row;
    io::append_time(row, t);
    row += ',';
    io::append_number(row, d);
    row += '\n';
    *csv_ << row;
    const double td[2] = {io::rounded_time(t), d};
    values_.add(0, td);
  }
  // Written before out.commit(); nothing without safety.
  void figure(io::StagedOutput& out, bool figures, std::vector<plot::Figure>& list) const {
    if (!csv_) return;
    csv_->flush();
    if (!figures) return;
    out.write("min_distance.dat", values_.text());
    plot::Figure f = plot::value_figure(
        "min_distance",
        "Minimum pairwise distance; dashed: contact at 2 radius = " + io::format_number(2 * radius_),
        "min |p_i - p_j|", "min_distance.dat", "min distance", values_);
    f.preamble.push_back("set arrow from graph 0, first " + io::format_number(2 * radius_) +
                         " to graph 1, first " + io::format_number(2 * radius_) +
                         " nohead dt 2 lw 2 lc rgb '#cc0000'");
    list.push_back(f);
  }

 private:
  std::ofstream* csv_ = nullptr;
  double radius_ = 0.0;
  plot::DecimatedBlocks values_;
};

// Tees the simulator's samples into the streamed CSVs and the figures' bounded data.
class HomingRunObserver : public HomingObserver {
 public:
  // figures false (--figures none): no figure data is kept.
  HomingRunObserver(scenario::HomingCsvStream& csv, const io::StagedOutput& out, int agents, int dimension,
                    bool figures)
      : csv_(csv),
        out_(out),
        figures_(figures),
        paths_(agents, 2 * dimension),
        values_(agents, 2),
        row_(static_cast<std::size_t>(2 * dimension)) {}
  void on_sample(double t, int agent, const Eigen::VectorXd& position, const Eigen::VectorXd& estimate,
                 double V) override {
    csv_.on_sample(t, agent, position, estimate, V);
    check_writes(out_, t);
    if (!figures_) return;
    const auto n = static_cast<std::size_t>(position.size());
    for (std::size_t i = 0; i < n; ++i)
      row_[i] = position[static_cast<Eigen::Index>(i)], row_[n + i] = estimate[static_cast<Eigen::Index>(i)];
    paths_.add(agent, row_.data());
    const double tv[2] = {io::rounded_time(t), V};
    values_.add(agent, tv);
  }
  void on_state_columns(double t, int agent, const Eigen::VectorXd& columns) override {
    csv_.on_state_columns(t, agent, columns);
  }
  void on_min_distance(double t, double d) override {
    if (distances) distances->add(t, d);
  }
  MinDistanceRecord* distances = nullptr;
  const plot::DecimatedBlocks& paths() const { return paths_; }
  const plot::DecimatedBlocks& values() const { return values_; }

 private:
  scenario::HomingCsvStream& csv_;
  const io::StagedOutput& out_;
  bool figures_;
  plot::DecimatedBlocks paths_, values_;
  std::vector<double> row_;
};

class FormationRunObserver : public FormationObserver {
 public:
  FormationRunObserver(scenario::FormationCsvStream& csv, const io::StagedOutput& out, int agents,
                       int dimension, bool with_estimates, bool figures)
      : csv_(csv),
        out_(out),
        figures_(figures),
        paths_(agents, with_estimates ? 2 * dimension : dimension),
        values_(1, 2),
        row_(static_cast<std::size_t>(2 * dimension)),
        with_estimates_(with_estimates) {}
  void on_sample(double t, const Eigen::MatrixXd& positions, const Eigen::MatrixXd* estimates,
                 double W) override {
    csv_.on_sample(t, positions, estimates, W);
    check_writes(out_, t);
    if (!figures_) return;
    const auto n = static_cast<std::size_t>(positions.rows());
    for (Eigen::Index k = 0; k < positions.cols(); ++k) {
      for (std::size_t i = 0; i < n; ++i) {
        row_[i] = positions(static_cast<Eigen::Index>(i), k);
        if (with_estimates_ && estimates) row_[n + i] = (*estimates)(static_cast<Eigen::Index>(i), k);
      }
      paths_.add(static_cast<int>(k), row_.data());
    }
    const double tw[2] = {io::rounded_time(t), W};
    values_.add(0, tw);
  }
  void on_state_columns(double t, const Eigen::MatrixXd& columns) override {
    csv_.on_state_columns(t, columns);
  }
  void on_min_distance(double t, double d) override {
    if (distances) distances->add(t, d);
  }
  MinDistanceRecord* distances = nullptr;
  const plot::DecimatedBlocks& paths() const { return paths_; }
  const plot::DecimatedBlocks& values() const { return values_; }

 private:
  scenario::FormationCsvStream& csv_;
  const io::StagedOutput& out_;
  bool figures_;
  plot::DecimatedBlocks paths_, values_;
  std::vector<double> row_;
  bool with_estimates_;
};

int run_formation(const scenario::Scenario& scenario, const RunArgs& args) {
  const auto problem_owner = scenario.formation_problem();
  const FormationProblem& problem = *problem_owner;
  const Eigen::MatrixXd start = formation_start(scenario.formation(), scenario.seed);
  const auto prediction = predict_formation(problem, scenario.formation(), scenario.simulation, start);
  warn_formation_unstable(prediction);
  print_warnings(scenario::formation_warnings(problem, prediction, scenario.simulation));
  const bool with_estimates = problem.has_estimates();
  const int n = problem.dimension(), m = problem.agent_count();
  const auto state_columns = problem.model.state_column_names(n);
  io::OutputFolder folder(args.out_dir, args.wait);  // every file below is one transaction
  warn_large_output(folder, scenario.simulation, m,
                    2 + (with_estimates ? 2 : 1) * n + static_cast<int>(state_columns.size()), 2, 1);
  io::StagedOutput out(args.out_dir);
  std::ofstream& trajectory = out.open("trajectory.csv");
  std::ofstream& metrics = out.open("metrics.csv");
  scenario::FormationCsvStream csv(trajectory, metrics, n, with_estimates, state_columns);
  FormationRunObserver observer(csv, out, m, n, with_estimates, args.formats.any());
  MinDistanceRecord distances(out, problem.safety);
  observer.distances = &distances;
  FormationResult result;
  {
    ProgressLine line("run", kProgressAfterSeconds);
    FormationProgress progress(observer, line, scenario.simulation);
    result = simulate_formation(problem, start, scenario.simulation, scenario.seed, &progress);
  }
  csv.flush();
  out.write("summary.json",
            scenario::formation_summary(scenario, problem, start, result, prediction).dump(2) + "\n");
  plot::Renderer renderer(args.formats);
  std::vector<plot::Figure> figures;
  if (args.formats.any()) {
    plot::PathFigureSpec spec;
    spec.title = with_estimates ? "Formation paths (lines) and each agent's estimate of itself (dots)"
                                : "Formation paths under the gradient law";
    spec.dimension = n;
    spec.with_estimates = with_estimates;
    spec.final_positions = result.final_positions;
    // X_eq moved onto the final positions: the inverse of the Kabsch fit aligned = R X + t.
    const auto& fit = result.alignment;
    if (fit.rotation.size())
      spec.target_outline =
          fit.rotation.transpose() * (problem.target_in_force(result.shape).colwise() - fit.translation);
    out.write("trajectory.dat", observer.paths().text());
    out.write("error.dat", observer.values().text());
    figures.push_back(plot::path_figure(spec, observer.paths()));
    figures.push_back(
        plot::value_figure("error",
                           problem.schedule.empty()
                               ? "Formation error W(t) after the best rigid alignment"
                               : "Formation error W(t) to the shape in force, after the best rigid alignment",
                           "W", "error.dat", "W(t)", observer.values()));
  }
  distances.figure(out, args.formats.any(), figures);
  out.commit();
  for (const auto& f : figures) draw(renderer, args.out_dir, f);
  folder.commit();
  std::cout << "formation (" << problem.law_name() << "): " << to_string(result.status) << " after "
            << result.steps << " steps (t = " << io::rounded_time(result.time) << "), " << m << " agents, W "
            << result.initial_W << " -> " << result.final_W << "; wrote " << args.out_dir
            << "/{trajectory.csv,metrics.csv,summary.json}\n";
  return kOk;
}

int run_homing(const scenario::Scenario& scenario, const RunArgs& args) {
  const auto prepared_owner = scenario.prepared_homing();
  const PreparedHoming& prepared = *prepared_owner;
  warn_unstable(prepared.prediction, prepared.problem.model);
  print_warnings(scenario::homing_warnings(prepared, scenario.simulation));
  const int n = scenario.homing().dimension();
  const int agents = static_cast<int>(prepared.agents.size());
  const auto state_columns = prepared.problem.model.state_column_names(n);
  io::OutputFolder folder(args.out_dir, args.wait);  // every file below is one transaction
  warn_large_output(folder, scenario.simulation, agents, 2 + 2 * n + static_cast<int>(state_columns.size()),
                    3, agents);
  io::StagedOutput out(args.out_dir);
  std::ofstream& trajectory = out.open("trajectory.csv");
  std::ofstream& metrics = out.open("metrics.csv");
  scenario::HomingCsvStream csv(trajectory, metrics, n, state_columns);
  HomingRunObserver observer(csv, out, agents, n, args.formats.any());
  MinDistanceRecord distances(out, prepared.problem.safety);
  observer.distances = &distances;
  HomingResult result;
  {
    ProgressLine line("run", kProgressAfterSeconds);
    HomingProgress progress(observer, line, scenario.simulation);
    result =
        simulate_homing(prepared.problem, prepared.agents, scenario.simulation, scenario.seed, &progress);
  }
  csv.flush();
  out.write("summary.json", scenario::homing_summary(scenario, prepared, result).dump(2) + "\n");
  plot::Renderer renderer(args.formats);
  std::vector<plot::Figure> figures;
  if (args.formats.any()) {
    plot::PathFigureSpec spec;
    spec.title = "Homing paths (lines) and position estimates in the anchor frame (dots)";
    spec.dimension = n;
    spec.with_estimates = true;
    spec.anchors = prepared.problem.true_anchors;
    spec.targets = scenario.homing().targets;
    spec.equilibria.resize(n, agents);
    spec.final_positions.resize(n, agents);
    for (int k = 0; k < agents; ++k) {
      spec.equilibria.col(k) = prepared.agents[static_cast<std::size_t>(k)].equilibrium;
      spec.final_positions.col(k) = result.agents[static_cast<std::size_t>(k)].final_position;
    }
    out.write("trajectory.dat", observer.paths().text());
    out.write("error.dat", observer.values().text());
    figures.push_back(plot::path_figure(spec, observer.paths()));
    figures.push_back(plot::value_figure("error", "V(t) = |x - x*|^2, x* the predicted equilibrium", "V",
                                         "error.dat", "V(t)", observer.values()));
  }
  distances.figure(out, args.formats.any(), figures);
  out.commit();
  for (const auto& f : figures) draw(renderer, args.out_dir, f);
  folder.commit();
  std::cout << "homing: " << to_string(result.status) << " after " << result.steps
            << " steps (t = " << io::rounded_time(result.time) << "), " << prepared.agents.size()
            << " agent(s); wrote " << args.out_dir << "/{trajectory.csv,metrics.csv,summary.json}\n";
  return kOk;
}

int run_scenario(const std::string& path, const RunArgs& args) {
  const scenario::Scenario scenario = scenario::load_scenario(path);
  return scenario.is_formation() ? run_formation(scenario, args) : run_homing(scenario, args);
}

}  // namespace

void register_run(CLI::App* cmd, Action& action) {
  auto scenario = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto figures = std::make_shared<std::string>("all");
  cmd->add_option("scenario", *scenario, "Scenario file (YAML; - reads standard input)")->required();
  cmd->add_option("--out", *out,
                  "Output folder (default out/<scenario name>); the previous run's files are replaced");
  add_figures_option(cmd, *figures);
  auto wait = std::make_shared<bool>(false);
  add_wait_flag(cmd, *wait);
  cmd->callback([&action, scenario, out, figures, wait] {
    action = [scenario, out, figures, wait] {
      RunArgs args{out->empty() ? default_out_dir(*scenario) : *out, plot::FigureFormats::parse(*figures),
                   *wait};
      return run_scenario(*scenario, args);
    };
  });
}

}  // namespace dcoupling::cli
