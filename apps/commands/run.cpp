// `dcoupling run SCENARIO.yaml [--out DIR]` and `dcoupling check [--json] SCENARIO.yaml`.
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <optional>

#include "command.hpp"
#include "run_progress.hpp"
#include "dcoupling/io/formation_output.hpp"
#include "dcoupling/io/homing_output.hpp"
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/io/scenario.hpp"
#include "dcoupling/plot/figures.hpp"

namespace dcoupling::cli {
namespace {

std::string default_out_dir(const std::string& scenario_path) {
  return (std::filesystem::path("out") / scenario_stem(scenario_path)).string();
}

void warn_unstable(const HomingPrediction& prediction) {
  if (prediction.verdict == Verdict::unstable)
    std::cerr << "warning: the closed loop C T^T is not Hurwitz (largest eigenvalue real part "
              << prediction.eigenvalues.front().real() << "); expect divergence\n";
  else if (prediction.verdict == Verdict::marginal)
    std::cerr << "warning: the closed loop C T^T is " << prediction.stability.describe()
              << " (an eigenvalue on the imaginary axis); expect no convergence\n";
}

void print_warnings(const std::vector<std::string>& warnings) {
  for (const auto& w : warnings) std::cerr << "warning: " << w << "\n";
}

// The verdict in words, for `check`.
std::string verdict_words(const StabilityClassification& c, const char* what) {
  switch (c.verdict) {
    case Verdict::stable:
      return std::string("stable: every eigenvalue of ") + what + " has real part < 0 beyond rounding";
    case Verdict::marginal:
      return c.polynomial_growth
                 ? std::string("marginal (polynomial growth): a defective eigenvalue of ") + what +
                       " on the imaginary axis; the error grows like a power of t, neither converging nor diverging exponentially"
                 : std::string("marginal: eigenvalues of ") + what +
                       " on the imaginary axis (to rounding); expect an orbit or no motion, not convergence";
    case Verdict::unstable:
      return std::string("UNSTABLE: an eigenvalue of ") + what + " has real part > 0; expect divergence";
  }
  return "";
}

void print_integrator(const IntegratorCheck& check, const SimulationOptions& options, Verdict verdict) {
  std::cout << "  integrator " << to_string(options.integrator) << " at dt " << options.dt << ": max |R(dt lambda)| = "
            << check.worst_amplification;
  if (verdict != Verdict::stable) {
    std::cout << " (the loop itself is " << to_string(verdict) << ")\n";
    return;
  }
  std::cout << (check.stable ? ", keeps the linearised loop stable" : ", does NOT keep the linearised loop stable")
            << "; largest stable dt ";
  if (std::isfinite(check.largest_stable_dt))
    std::cout << check.largest_stable_dt << "\n";
  else
    std::cout << "unbounded\n";
}

void print_points(const char* label, const Eigen::MatrixXd& points, std::size_t limit = 8) {
  std::cout << "  " << label;
  for (Eigen::Index k = 0; k < points.cols() && static_cast<std::size_t>(k) < limit; ++k) {
    std::cout << " [";
    for (Eigen::Index i = 0; i < points.rows(); ++i) std::cout << (i ? ", " : "") << points(i, k);
    std::cout << "]";
  }
  if (static_cast<std::size_t>(points.cols()) > limit) std::cout << " ... (" << points.cols() << " agents)";
  std::cout << "\n";
}

// trajectory.{svg,png} (2-D only) and error.{svg,png} beside the CSVs; a missing gnuplot is a warning.
void draw_run_figures(const std::string& out_dir, int dimension, int agents, bool with_estimates,
                      const std::string& error_column, bool per_agent_error) {
  std::string error;
  const int shown = std::min(agents, 16);
  if (dimension == 2 &&
      !plot::render(plot::trajectory_figure("trajectory", "Paths (lines) and estimates (dots)", "trajectory.csv", shown,
                                            with_estimates),
                    out_dir, &error))
    std::cerr << "warning: " << error << "\n";
  const std::string title = error_column == "V" ? "V(t) = |x - x*|^2" : "Formation error W(t) (eq:formation_error)";
  if (!plot::render(plot::error_figure("error", title, "metrics.csv", error_column, per_agent_error ? shown : 0, true),
                    out_dir, &error))
    std::cerr << "warning: " << error << "\n";
}

void warn_formation_unstable(const std::optional<FormationPrediction>& prediction) {
  if (!prediction) return;
  const FormationLinearization& lin = prediction->deciding();
  const char* where = prediction->at_start ? "at the rotated start's equilibrium R X_eq + r" : "at X_eq";
  if (lin.verdict == Verdict::unstable)
    std::cerr << "warning: linearised " << where << " the formation loop has an eigenvalue with real part "
              << lin.largest_transverse_real_part << " > 0 (besides the rigid motions); expect divergence\n";
}

int run_formation(const io::Scenario& scenario, const std::string& out_dir) {
  const FormationProblem problem = prepare_formation(scenario.formation);
  const Eigen::MatrixXd start = formation_start(scenario.formation, scenario.seed);
  const auto prediction = predict_formation(problem, scenario.formation, scenario.simulation);
  warn_formation_unstable(prediction);
  print_warnings(io::formation_warnings(problem, prediction, scenario.simulation));
  io::FormationCsvRecorder recorder(problem.dimension(), problem.law() == FormationLaw::distance_coupled);
  FormationResult result;
  {
    ProgressLine line("run", kProgressAfterSeconds);
    FormationProgress observer(recorder, line, scenario.simulation);
    result = simulate_formation(problem, start, scenario.simulation, scenario.seed, &observer);
  }
  io::StagedOutput out(out_dir);
  out.write("trajectory.csv", recorder.trajectory_csv());
  out.write("metrics.csv", recorder.metrics_csv());
  out.write("summary.json", io::formation_summary(scenario, problem, start, result, prediction).dump(2) + "\n");
  out.commit();
  draw_run_figures(out_dir, problem.dimension(), problem.agent_count(), problem.law() == FormationLaw::distance_coupled,
                   "W", false);
  std::cout << "formation (" << to_string(problem.law()) << "): " << to_string(result.status) << " after "
            << result.steps << " steps (t = " << result.time << "), " << problem.agent_count() << " agents, W "
            << result.initial_W << " -> " << result.final_W << "; wrote " << out_dir
            << "/{trajectory.csv,metrics.csv,summary.json}\n";
  return kOk;
}

int check_formation(const io::Scenario& scenario, const std::string& path) {
  const FormationScenario& f = scenario.formation;
  const FormationProblem problem = prepare_formation(f);
  const Eigen::MatrixXd start = formation_start(f, scenario.seed);
  std::cout << path << ": valid formation scenario\n"
            << "  dimension " << problem.dimension() << ", " << problem.agent_count() << " agents, law "
            << to_string(problem.law()) << ", noise " << f.noise.name();
  if (!f.noise.is_exact()) std::cout << " (" << f.noise.magnitude << ")";
  std::cout << "\n" << std::setprecision(6);
  if (const auto* dc = std::get_if<DistanceCoupledFormation>(&problem.controller)) {
    const auto& est = dc->estimator();
    std::cout << "  pairs " << est.pair_set().describe() << " (" << est.pair_count() << "), cond(A^T A) = "
              << est.gram_condition_number() << "\n  gain C =";
    const Eigen::MatrixXd& C = dc->gain();
    if (C.isApprox(C(0, 0) * Eigen::MatrixXd::Identity(C.rows(), C.cols()), 0.0)) {
      std::cout << " " << C(0, 0) << " I";
    } else {
      for (Eigen::Index r = 0; r < C.rows(); ++r) {
        std::cout << " [";
        for (Eigen::Index c = 0; c < C.cols(); ++c) std::cout << (c ? ", " : "") << C(r, c) + 0.0;
        std::cout << "]";
      }
    }
    std::cout << "\n";
  } else {
    const auto& g = std::get<GradientFormation>(problem.controller);
    std::cout << "  gain k = " << g.gain() << ", edges "
              << (g.is_complete_graph() ? std::string("complete") : std::string("listed")) << " (" << g.edges().size()
              << ")";
    if (io::linearization_affordable(problem)) {
      const int rank = g.rigidity_rank();
      std::cout << ", rigidity rank " << rank << " of " << g.rigid_rank() << " needed: "
                << (rank == g.rigid_rank() ? "infinitesimally rigid" : "FLEXIBLE (the edges do not fix the shape)");
    }
    std::cout << "\n";
  }
  print_points("start", start);
  std::cout << "  W(start) = " << formation_error(start, problem.target()) << ", simulation " << to_string(scenario.simulation.integrator)
            << " dt " << scenario.simulation.dt << " for " << scenario.simulation.duration << " ("
            << scenario.simulation.step_count() << " steps)\n";
  const auto prediction = predict_formation(problem, f, scenario.simulation);
  if (prediction) {
    const auto describe = [](const FormationLinearization& lin, const char* where) {
      std::cout << "  linearised " << where << ": " << lin.rigid_modes
                << " rigid-motion modes set aside, largest other real part " << lin.largest_transverse_real_part << ": "
                << (lin.locally_stable ? "locally stable" : lin.stability.describe()) << "\n"
                << "    " << verdict_words(lin.stability, "the linearised loop") << "\n";
    };
    describe(prediction->at_target, "at X_eq");
    if (prediction->at_start) describe(*prediction->at_start, "at R X_eq + r (the rotated start's equilibrium)");
    std::cout << "  prediction for this run: " << prediction->deciding().stability.describe() << "\n";
    print_integrator(prediction->integrator, scenario.simulation, prediction->deciding().verdict);
  } else {
    std::cout << "  linearisation skipped (n m = " << problem.dimension() * problem.agent_count() << " is large)\n";
  }
  warn_formation_unstable(prediction);
  print_warnings(io::formation_warnings(problem, prediction, scenario.simulation));
  return kOk;
}

int run_homing(const io::Scenario& scenario, const std::string& out_dir) {
  const PreparedHoming prepared = prepare_homing(scenario.homing);
  warn_unstable(prepared.prediction);
  print_warnings(io::homing_warnings(prepared, scenario.simulation));
  io::HomingCsvRecorder recorder(scenario.homing.dimension());
  HomingResult result;
  {
    ProgressLine line("run", kProgressAfterSeconds);
    HomingProgress observer(recorder, line, scenario.simulation);
    result = simulate_homing(prepared.problem, prepared.agents, scenario.simulation, scenario.seed, &observer);
  }
  io::StagedOutput out(out_dir);
  out.write("trajectory.csv", recorder.trajectory_csv());
  out.write("metrics.csv", recorder.metrics_csv());
  out.write("summary.json", io::homing_summary(scenario, prepared, result).dump(2) + "\n");
  out.commit();
  draw_run_figures(out_dir, scenario.homing.dimension(), static_cast<int>(prepared.agents.size()), true, "V", true);
  std::cout << "homing: " << to_string(result.status) << " after " << result.steps << " steps (t = " << result.time
            << "), " << prepared.agents.size() << " agent(s); wrote " << out_dir << "/{trajectory.csv,metrics.csv,summary.json}\n";
  return kOk;
}

int run_scenario(const std::string& path, const std::string& out_dir) {
  const io::Scenario scenario = io::load_scenario(path);
  return scenario.task == io::Task::formation ? run_formation(scenario, out_dir) : run_homing(scenario, out_dir);
}

int check_homing(const io::Scenario& scenario, const std::string& path) {
  const PreparedHoming prepared = prepare_homing(scenario.homing);
  const auto& est = prepared.problem.estimator;
  std::cout << path << ": valid homing scenario\n"
            << "  dimension " << est.dimension() << ", " << est.anchor_count() << " anchors, pairs "
            << est.pair_set().describe() << " (" << est.pair_count() << ")\n"
            << "  cond(A^T A) = " << std::setprecision(6) << est.gram_condition_number() << "\n"
            << "  closed-loop eigenvalues of C T^T:";
  for (const auto& z : prepared.prediction.eigenvalues) std::cout << " (" << z.real() << (z.imag() < 0 ? "" : "+") << z.imag() << "i)";
  std::cout << "\n  predicted " << (prepared.prediction.verdict == Verdict::unstable ? std::string("UNSTABLE")
                                                                                    : prepared.prediction.stability.describe())
            << "\n    " << verdict_words(prepared.prediction.stability, "C T^T") << "\n";
  print_integrator(check_integrator(prepared.prediction.stability, scenario.simulation.integrator, scenario.simulation.dt),
                   scenario.simulation, prepared.prediction.verdict);
  for (std::size_t k = 0; k < prepared.agents.size(); ++k) {
    std::cout << "  agent " << k << " equilibrium [";
    const auto& e = prepared.agents[k].equilibrium;
    for (Eigen::Index i = 0; i < e.size(); ++i) std::cout << (i ? ", " : "") << e[i];
    std::cout << "]\n";
  }
  warn_unstable(prepared.prediction);
  print_warnings(io::homing_warnings(prepared, scenario.simulation));
  return kOk;
}

int check_scenario(const std::string& path) {
  const io::Scenario scenario = io::load_scenario(path);
  return scenario.task == io::Task::formation ? check_formation(scenario, path) : check_homing(scenario, path);
}

// `check --json`: the validation result, the conditioning and the prediction, with the
// prediction objects built by the same functions that write summary.json.
nlohmann::json check_json(const io::Scenario& scenario) {
  nlohmann::json out{{"scenario", scenario.source}, {"valid", true}};
  if (scenario.task == io::Task::formation) {
    const FormationProblem problem = prepare_formation(scenario.formation);
    out["task"] = "formation";
    out["dimension"] = problem.dimension();
    out["agents"] = problem.agent_count();
    out["controller"] = io::formation_controller_json(problem);
    nlohmann::json conditioning = nlohmann::json::object();
    for (const char* key : {"condition_number", "rigidity_rank", "rigid_rank"})
      if (out["controller"].contains(key)) conditioning[key] = out["controller"][key];
    out["conditioning"] = conditioning;
    const Eigen::MatrixXd start = formation_start(scenario.formation, scenario.seed);
    out["start"] = io::to_json_points(start);
    out["initial_W"] = formation_error(start, problem.target());
    if (const auto prediction = predict_formation(problem, scenario.formation, scenario.simulation)) {
      out["linearization"] = io::linearization_json(prediction->at_target);
      out["prediction"] = io::formation_prediction_json(*prediction, scenario.simulation);
      out["warnings"] = io::formation_warnings(problem, prediction, scenario.simulation);
    } else {
      out["warnings"] = io::formation_warnings(problem, std::nullopt, scenario.simulation);
    }
  } else {
    const PreparedHoming prepared = prepare_homing(scenario.homing);
    out["task"] = "homing";
    out["dimension"] = scenario.homing.dimension();
    out["conditioning"] = {{"condition_number", prepared.problem.estimator.gram_condition_number()}};
    out["anchor_condition_number"] = prepared.problem.estimator.gram_condition_number();
    out["prediction"] = io::prediction_json(prepared.prediction, prepared.agents, scenario.simulation);
    out["warnings"] = io::homing_warnings(prepared, scenario.simulation);
  }
  out["simulation"] = {{"integrator", std::string(to_string(scenario.simulation.integrator))},
                       {"dt", scenario.simulation.dt},
                       {"duration", scenario.simulation.duration},
                       {"steps", scenario.simulation.step_count()}};
  return out;
}

nlohmann::json error_json(const std::string& file, int line, int column, const std::string& key,
                          const std::string& message) {
  const auto or_null = [](int v) { return v > 0 ? nlohmann::json(v) : nlohmann::json(nullptr); };
  return {{"error",
           {{"file", file},
            {"line", or_null(line)},
            {"column", or_null(column)},
            {"key", key.empty() ? nlohmann::json(nullptr) : nlohmann::json(key)},
            {"message", message}}}};
}

// Every failure is a JSON document too (on stdout, with the usual exit code), so a script
// reads one stream; the text message still goes to stderr.
int check_scenario_json(const std::string& path) {
  const std::string file = path == "-" ? "<stdin>" : path;
  try {
    std::cout << check_json(io::load_scenario(path)).dump(2) << "\n";
    return kOk;
  } catch (const io::InputError& e) {
    std::cout << error_json(e.where().file, e.where().line, e.where().column, e.key(), e.message()).dump(2) << "\n";
    std::cerr << "error: " << e.what() << "\n";
    return kBadInput;
  } catch (const std::invalid_argument& e) {
    std::cout << error_json(file, 0, 0, "", e.what()).dump(2) << "\n";
    std::cerr << "error: " << file << ": " << e.what() << "\n";
    return kBadInput;
  }
}

}  // namespace

void register_run(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("run", "Simulate a scenario and write trajectory.csv, metrics.csv, summary.json");
  auto scenario = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  cmd->add_option("scenario", *scenario, "Scenario file (YAML; - reads standard input)")->required();
  cmd->add_option("--out", *out, "Output folder (default out/<scenario name>); existing files are replaced");
  cmd->callback([&action, scenario, out] {
    action = [scenario, out] { return run_scenario(*scenario, out->empty() ? default_out_dir(*scenario) : *out); };
  });
}

void register_check(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("check", "Validate a scenario and print the prediction without simulating");
  auto scenario = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("scenario", *scenario, "Scenario file (YAML; - reads standard input)")->required();
  cmd->add_flag("--json", *json,
                "Print one JSON document: validity, conditioning, prediction (as in summary.json); errors as "
                "{\"error\": {file, line, column, key, message}}");
  cmd->callback([&action, scenario, json] {
    action = [scenario, json] { return *json ? check_scenario_json(*scenario) : check_scenario(*scenario); };
  });
}

}  // namespace dcoupling::cli
