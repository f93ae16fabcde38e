// `dcoupling check [--json] SCENARIO.yaml`: the scenario validated and its prediction
// printed (or written as one JSON document), without simulating.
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

// The verdict in words, for `check`.
std::string verdict_words(const StabilityClassification& c, const char* what) {
  switch (c.verdict) {
    case Verdict::stable:
      return std::string("stable: every eigenvalue of ") + what + " has real part < 0 beyond rounding";
    case Verdict::marginal:
      return c.polynomial_growth
                 ? std::string("marginal (polynomial growth): a defective eigenvalue of ") + what +
                       " on the imaginary axis; the error grows like a power of t, neither converging nor "
                       "diverging exponentially"
                 : std::string("marginal: eigenvalues of ") + what +
                       " on the imaginary axis (to rounding); expect an orbit or no motion, not convergence";
    case Verdict::unstable:
      return std::string("UNSTABLE: an eigenvalue of ") + what + " has real part > 0; expect divergence";
    case Verdict::unknown: return std::string("unknown: the eigenvalues of ") + what + " were not computed";
  }
  return "";
}

void print_integrator(const IntegratorCheck& check, const SimulationOptions& options, Verdict verdict) {
  std::cout << "  integrator " << to_string(options.integrator) << " at dt " << options.dt
            << ": max |R(dt lambda)| = " << check.worst_amplification;
  if (verdict == Verdict::marginal) {
    // The continuous loop neither converges nor diverges: the integrator decides which it does.
    std::cout << " (the loop itself is marginal); the discretised loop is " << to_string(check.verdict)
              << "; largest stable dt ";
    if (!(check.largest_stable_dt > 0.0))
      std::cout << "none\n";
    else if (std::isfinite(check.largest_stable_dt))
      std::cout << check.largest_stable_dt << "\n";
    else
      std::cout << "unbounded\n";
    return;
  }
  if (verdict != Verdict::stable) {
    std::cout << " (the loop itself is " << to_string(verdict) << ")\n";
    return;
  }
  std::cout << (check.stable ? ", keeps the linearised loop stable"
                             : ", does NOT keep the linearised loop stable")
            << "; largest stable dt ";
  if (std::isfinite(check.largest_stable_dt))
    std::cout << check.largest_stable_dt << "\n";
  else
    std::cout << "unbounded\n";
}

// Sampled data, for `check`: the lifted loop's verdict and its margins in period and delay.
void print_sampled(const SampledLoopPrediction& s, const SimulationOptions& options) {
  const auto steps = std::llround(s.period / options.dt);
  std::cout << "  sampled data: period " << s.period << " s (" << steps << " step" << (steps == 1 ? "" : "s")
            << " of dt), delay " << s.delay << ": ";
  if (s.verdict == Verdict::unknown)
    std::cout << "not analysed -> unknown (" << s.note.substr(s.note.find("not computed")) << ")\n";
  else
    std::cout << "spectral radius " << s.spectral_radius << " -> "
              << (s.verdict == Verdict::unstable ? std::string("UNSTABLE")
                                                 : std::string(to_string(s.verdict)))
              << "\n";
  if (s.margins_computed) {
    std::cout << "    largest stable period at delay " << s.delay << ": ";
    if (!std::isfinite(s.largest_stable_period))
      std::cout << "unbounded (stable at every period searched, up to " << s.period_search_limit << " s)\n";
    else if (s.largest_stable_period > 0.0)
      std::cout << s.largest_stable_period << " s\n";
    else
      std::cout << "none (not even a short period is stable)\n";
    std::cout << "    largest stable delay at period " << s.period << ": ";
    if (s.largest_stable_delay < 0)
      std::cout << "none (unstable without delay)\n";
    else
      std::cout << s.largest_stable_delay
                << (s.delay_search_capped ? " or more (the search stops there)" : "") << " periods ("
                << s.largest_stable_delay * s.period << " s)\n";
  } else {
    std::cout << "    margins not searched (the lifted loop is too large)\n";
  }
  std::cout << "    lifted loop: " << s.note << "\n";
}

// The agents' body, for `check` (nothing for the paper's unsaturated single integrator).
void print_agent_model(const AgentModel& model) {
  if (scenario::writes_agent_model(model)) scenario::write_agent_model_check(model, std::cout);
}

// Dropouts and NLOS outliers, for `check` (nothing without them).
// `safety:`: the filter's settings, and that the prediction is local with it.
void print_safety(const std::optional<SafetySettings>& safety) {
  if (!safety) return;
  const auto& f = safety->filter;
  std::cout << "  safety: barrier filter, radius " << io::format_number(f.radius) << ", margin "
            << io::format_number(f.margin)
            << (safety->margin_auto ? " (auto: the range and estimate error bound)" : "") << ", gamma "
            << io::format_number(f.gamma) << ", " << f.neighbours << " neighbours"
            << (f.has_boundary() ? ", arena walls" : "") << "\n    " << scenario::safety_prediction_note()
            << "\n";
}

void print_range_faults(const NoiseModel& noise) {
  if (!noise.has_range_faults()) return;
  std::cout << "  range faults:";
  if (noise.dropout > 0.0) std::cout << " dropout " << noise.dropout;
  if (noise.outlier_probability > 0.0)
    std::cout << " outliers " << noise.outlier_probability << " of +U[" << noise.outlier_low << ", "
              << noise.outlier_high << "]";
  std::cout << "\n    prediction: " << noise.prediction_scope() << "\n";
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

int check_formation(const scenario::Scenario& scenario, const std::string& path) {
  const FormationScenario& f = scenario.formation();
  const auto problem_owner = scenario.formation_problem();
  const FormationProblem& problem = *problem_owner;
  const Eigen::MatrixXd start = formation_start(f, scenario.seed);
  std::cout << path << ": valid formation scenario\n"
            << "  dimension " << problem.dimension() << ", " << problem.agent_count() << " agents, law "
            << problem.law_name() << ", noise " << f.noise.name();
  if (!f.noise.is_exact()) std::cout << " (" << f.noise.magnitude << ")";
  std::cout << "\n" << std::setprecision(6);
  std::cout << scenario::law_check_text(problem.controller);
  print_agent_model(problem.model);
  print_range_faults(f.noise);
  print_safety(problem.safety);
  print_points("start", start);
  if (!problem.schedule.empty()) {
    std::cout << "  formation_schedule: " << problem.schedule.size() << " shapes, switching at t =";
    for (const auto& phase : problem.schedule) std::cout << " " << phase.t;
    std::cout << "; the prediction below is for the last shape (t = " << problem.schedule.back().t << ")\n";
  }
  std::cout << "  W(start) = " << formation_error(start, problem.target_in_force(0)) << ", simulation "
            << to_string(scenario.simulation.integrator) << " dt " << scenario.simulation.dt << " for "
            << scenario.simulation.duration << " (" << scenario.simulation.step_count() << " steps)\n";
  const auto prediction = predict_formation(problem, f, scenario.simulation, start);
  if (prediction) {
    const auto describe = [](const FormationLinearization& lin, const char* where) {
      std::cout << "  linearised " << where << ": " << lin.rigid_modes
                << " rigid-motion modes set aside, largest other real part "
                << lin.largest_transverse_real_part << ": "
                << (lin.locally_stable ? "locally stable" : lin.stability.describe()) << "\n"
                << "    " << verdict_words(lin.stability, "the linearised loop") << "\n";
    };
    describe(prediction->at_target, "at X_eq");
    if (prediction->at_start)
      describe(*prediction->at_start, "at R X_eq + r (the rotated start's equilibrium)");
    if (prediction->start_rotation_deg)
      std::cout << "  start rotation (Kabsch, X_eq onto the start): " << *prediction->start_rotation_deg
                << " deg\n";
    const StableRotationBand& band = prediction->rotation_band;
    if (band.full_circle)
      std::cout << "  stable rotation band: every rotation R(theta) X_eq\n";
    else if (band.computed)
      std::cout << "  stable rotation band: " << scenario::rotation_band_text(band)
                << " (the rotations theta of R(theta) "
                << "X_eq where the loop is stable, around " << band.grown_from_deg << " deg)\n";
    else
      std::cout << "  stable rotation band: none (" << band.note << ")\n";
    if (!prediction->sampled)
      std::cout << "  prediction for this run: " << prediction->deciding().stability.describe() << "\n";
    print_integrator(prediction->integrator, scenario.simulation, prediction->deciding().verdict);
    if (prediction->sampled) {
      print_sampled(*prediction->sampled, scenario.simulation);
      std::cout << "  prediction for this run: " << to_string(prediction->sampled->verdict)
                << " (sampled data)\n";
    }
  } else {
    std::cout << "  prediction for this run: unknown (" << linearization_skipped_reason(problem.controller)
              << ")\n";
  }
  warn_formation_unstable(prediction);
  print_warnings(scenario::formation_warnings(problem, prediction, scenario.simulation));
  return kOk;
}

int check_homing(const scenario::Scenario& scenario, const std::string& path) {
  const auto prepared_owner = scenario.prepared_homing();
  const PreparedHoming& prepared = *prepared_owner;
  const auto& est = prepared.problem.estimator;
  std::cout << path << ": valid homing scenario\n"
            << "  dimension " << est.dimension() << ", " << est.anchor_count() << " anchors, pairs "
            << est.pair_set().describe() << " (" << est.pair_count() << ")\n"
            << "  cond(A^T A) = " << std::setprecision(6) << est.gram_condition_number() << "\n";
  print_agent_model(prepared.problem.model);
  print_range_faults(scenario.homing().noise);
  print_safety(prepared.problem.safety);
  std::cout << "  closed-loop eigenvalues of " << homing_loop_name(prepared.problem.model) << ":";
  for (const auto& z : prepared.prediction.eigenvalues)
    std::cout << " (" << z.real() << (z.imag() < 0 ? "" : "+") << z.imag() << "i)";
  std::cout << "\n  predicted "
            << (prepared.prediction.verdict == Verdict::unstable ? std::string("UNSTABLE")
                                                                 : prepared.prediction.stability.describe())
            << "\n    "
            << verdict_words(prepared.prediction.stability, homing_loop_name(prepared.problem.model).c_str())
            << "\n";
  print_integrator(
      check_integrator(prepared.prediction.stability, scenario.simulation.integrator, scenario.simulation.dt),
      scenario.simulation, prepared.prediction.verdict);
  if (prepared.prediction.sampled) {
    print_sampled(*prepared.prediction.sampled, scenario.simulation);
    std::cout << "  prediction for this run: " << to_string(prepared.prediction.sampled->verdict)
              << " (sampled data)\n";
  }
  const auto print_vector = [](const Eigen::VectorXd& e) {
    std::cout << "[";
    for (Eigen::Index i = 0; i < e.size(); ++i) std::cout << (i ? ", " : "") << e[i];
    std::cout << "]";
  };
  if (scenario::has_waypoints(prepared.agents))
    std::cout << "  waypoints: the equilibrium is that of " << scenario::waypoints_prediction_note() << "\n";
  for (std::size_t k = 0; k < prepared.agents.size(); ++k) {
    std::cout << "  agent " << k << " equilibrium ";
    print_vector(prepared.agents[k].equilibrium);
    std::cout << "\n";
    for (const auto& wp : prepared.agents[k].waypoints) {
      std::cout << "    from t = " << wp.t << ": target ";
      print_vector(wp.target);
      std::cout << ", equilibrium ";
      print_vector(wp.equilibrium);
      std::cout << "\n";
    }
  }
  warn_unstable(prepared.prediction, prepared.problem.model);
  print_warnings(scenario::homing_warnings(prepared, scenario.simulation));
  return kOk;
}

int check_scenario(const std::string& path) {
  const scenario::Scenario scenario = scenario::load_scenario(path);
  const std::string name = path == "-" ? "<stdin>" : path;  // as the messages name it
  return scenario.is_formation() ? check_formation(scenario, name) : check_homing(scenario, name);
}

// `check --json`: the validation result, the conditioning and the prediction, with the
// prediction objects built by the same functions that write summary.json.
nlohmann::json check_json(const scenario::Scenario& scenario) {
  nlohmann::json out{{"scenario", scenario.source}, {"valid", true}};
  if (scenario.is_formation()) {
    const auto problem_owner = scenario.formation_problem();
    const FormationProblem& problem = *problem_owner;
    out["task"] = "formation";
    out["dimension"] = problem.dimension();
    out["agents"] = problem.agent_count();
    out["controller"] = scenario::formation_controller_json(problem);
    nlohmann::json conditioning = nlohmann::json::object();
    for (const char* key : {"condition_number", "rigidity_rank", "rigid_rank"})
      if (out["controller"].contains(key)) conditioning[key] = out["controller"][key];
    out["conditioning"] = conditioning;
    const Eigen::MatrixXd start = formation_start(scenario.formation(), scenario.seed);
    out["start"] = scenario::to_json_points(start);
    out["initial_W"] = formation_error(start, problem.target_in_force(0));
    if (scenario::writes_agent_model(problem.model))
      out["agent_model"] = scenario::agent_model_json(problem.model);
    if (const auto prediction =
            predict_formation(problem, scenario.formation(), scenario.simulation, start)) {
      out["linearization"] = scenario::linearization_json(prediction->at_target);
      out["prediction"] = scenario::formation_prediction_json(*prediction, scenario.simulation);
      if (const std::string note = problem.model.prediction_note(); !note.empty())
        out["prediction"]["note"] = note;
      out["warnings"] = scenario::formation_warnings(problem, prediction, scenario.simulation);
      scenario::add_range_faults_json(out, scenario.formation().noise);
      if (problem.control.sampled()) out["control"] = scenario::control_json(problem.control);
      if (!problem.schedule.empty())
        out["prediction"]["target"] =
            "the last shape of formation_schedule (t = " + io::format_number(problem.schedule.back().t) + ")";
    } else {
      out["prediction"] = scenario::unknown_formation_prediction_json(problem);
      out["warnings"] = scenario::formation_warnings(problem, std::nullopt, scenario.simulation);
    }
  } else {
    const auto prepared_owner = scenario.prepared_homing();
    const PreparedHoming& prepared = *prepared_owner;
    out["task"] = "homing";
    out["dimension"] = scenario.homing().dimension();
    out["conditioning"] = {{"condition_number", prepared.problem.estimator.gram_condition_number()}};
    out["anchor_condition_number"] = prepared.problem.estimator.gram_condition_number();
    out["prediction"] = scenario::prediction_json(prepared.prediction, prepared.agents, scenario.simulation);
    if (scenario::has_waypoints(prepared.agents))
      out["prediction"]["target"] = scenario::waypoints_prediction_note();
    if (scenario::writes_agent_model(prepared.problem.model))
      out["agent_model"] = scenario::agent_model_json(prepared.problem.model);
    out["warnings"] = scenario::homing_warnings(prepared, scenario.simulation);
    scenario::add_range_faults_json(out, scenario.homing().noise);
    if (prepared.problem.control.sampled()) out["control"] = scenario::control_json(prepared.problem.control);
  }
  const std::optional<SafetySettings> safety = scenario.is_formation()
                                                   ? scenario.formation_problem()->safety
                                                   : scenario.prepared_homing()->problem.safety;
  if (safety) {
    out["safety"] = {{"radius", safety->filter.radius},
                     {"margin", safety->filter.margin},
                     {"margin_auto", safety->margin_auto},
                     {"gamma", safety->filter.gamma},
                     {"neighbours", safety->filter.neighbours}};
    out["prediction"]["safety"] = scenario::safety_prediction_note();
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

// Every failure is a JSON document too (on stdout, with the usual exit code), and nothing
// goes to stderr, so `check --json FILE 2>&1` is still one JSON document.
int check_scenario_json(const std::string& path) {
  const std::string file = path == "-" ? "<stdin>" : path;
  try {
    std::cout << check_json(scenario::load_scenario(path)).dump(2) << "\n";
    return kOk;
  } catch (const io::InputError& e) {
    std::cout << error_json(e.where().file, e.where().line, e.where().column, e.key(), e.message()).dump(2)
              << "\n";
    return kBadInput;
  } catch (const std::invalid_argument& e) {
    std::cout << error_json(file, 0, 0, "", e.what()).dump(2) << "\n";
    return kBadInput;
  } catch (const std::exception& e) {
    std::cout << error_json(file, 0, 0, "", e.what()).dump(2) << "\n";
    return kFailure;
  }
}

}  // namespace

bool wants_check_json(int argc, const char* const* argv) {
  if (argc < 2 || std::string(argv[1]) != "check") return false;
  for (int i = 2; i < argc; ++i)
    if (std::string(argv[i]) == "--json") return true;
  return false;
}

void print_check_json_option_error(int argc, const char* const* argv, const std::string& message) {
  // The scenario, if one was given: the first word that is not an option.
  std::string file;
  for (int i = 2; i < argc && file.empty(); ++i)
    if (argv[i][0] != '-' || std::string(argv[i]) == "-")
      file = std::string(argv[i]) == "-" ? "<stdin>" : argv[i];
  nlohmann::json j = error_json(file, 0, 0, "", message);
  if (file.empty()) j["error"]["file"] = nullptr;
  std::cout << j.dump(2) << "\n";
}

void register_check(CLI::App* cmd, Action& action) {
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
