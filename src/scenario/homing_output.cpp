#include "dcoupling/scenario/homing_output.hpp"
#include "dcoupling/core/shape_text.hpp"
#include "dcoupling/scenario/detail/summary_json.hpp"

#include <cmath>
#include <numbers>

#include "agent_body_keys.hpp"
#include "dcoupling/io/number_format.hpp"

namespace dcoupling::scenario {

std::string coordinate_header(int dimension, const std::string& prefix) {
  static const char* names[] = {"x", "y", "z"};
  std::string out;
  for (int i = 0; i < dimension; ++i) {
    if (i) out += ',';
    out += prefix + (dimension <= 3 ? std::string(names[i]) : "x" + value_text(i + 1));
  }
  return out;
}

std::string trajectory_header(int dimension, bool with_estimates,
                              const std::vector<std::string>& state_columns) {
  std::string out = "t,agent," + coordinate_header(dimension);
  if (with_estimates) out += "," + coordinate_header(dimension, "est_");
  for (const auto& name : state_columns) out += "," + name;
  return out + "\n";
}

HomingCsvRecorder::HomingCsvRecorder(int dimension, const std::vector<std::string>& state_columns)
    : trajectory_header_(trajectory_header(dimension, true, state_columns)) {}

void HomingCsvRecorder::on_state_columns(double, int, const Eigen::VectorXd& columns) {
  state_columns_ = columns;
}

void HomingCsvRecorder::on_sample(double t, int agent, const Eigen::VectorXd& position,
                                  const Eigen::VectorXd& estimate, double V) {
  if (agent >= static_cast<int>(agents_.size())) agents_.resize(static_cast<std::size_t>(agent) + 1);
  agents_[static_cast<std::size_t>(agent)].push_back({t, position, estimate, V, state_columns_});
}

std::string HomingCsvRecorder::trajectory_rows(std::optional<int> agent_label) const {
  std::string out;
  for (std::size_t k = 0; k < agents_.size(); ++k)
    for (const HomingSample& sample : agents_[k]) {
      io::append_time(out, sample.t);
      out += ',';
      out += value_text(agent_label ? *agent_label : static_cast<int>(k));
      for (Eigen::Index i = 0; i < sample.position.size(); ++i)
        out += ',', io::append_number(out, sample.position[i]);
      for (Eigen::Index i = 0; i < sample.estimate.size(); ++i)
        out += ',', io::append_number(out, sample.estimate[i]);
      for (Eigen::Index i = 0; i < sample.state_columns.size(); ++i)
        out += ',', io::append_number(out, sample.state_columns[i]);
      out += '\n';
    }
  return out;
}

std::string HomingCsvRecorder::trajectory_csv() const { return trajectory_header_ + trajectory_rows(); }

std::string HomingCsvRecorder::metrics_csv() const {
  std::string out = "t,agent,V\n";
  for (std::size_t k = 0; k < agents_.size(); ++k)
    for (const HomingSample& sample : agents_[k]) {
      io::append_time(out, sample.t);
      out += ',';
      out += value_text(k);
      out += ',';
      io::append_number(out, sample.V);
      out += '\n';
    }
  return out;
}

namespace {
constexpr std::size_t kFlushBytes = 1 << 20;
}

HomingCsvStream::HomingCsvStream(std::ostream& trajectory, std::ostream& metrics, int dimension,
                                 const std::vector<std::string>& state_columns)
    : trajectory_out_(trajectory), metrics_out_(metrics) {
  trajectory_ = trajectory_header(dimension, true, state_columns);
  metrics_ = "t,agent,V\n";
}

void HomingCsvStream::on_sample(double t, int agent, const Eigen::VectorXd& position,
                                const Eigen::VectorXd& estimate, double V) {
  const std::size_t row_start = trajectory_.size(), metrics_start = metrics_.size();
  io::append_time(trajectory_, t);
  trajectory_ += ',';
  trajectory_ += value_text(agent);
  metrics_.append(trajectory_, row_start, std::string::npos);
  bool finite = std::isfinite(V);
  for (Eigen::Index i = 0; i < position.size(); ++i) {
    finite = finite && std::isfinite(position[i]);
    trajectory_ += ',', io::append_number(trajectory_, position[i]);
  }
  for (Eigen::Index i = 0; i < estimate.size(); ++i) {
    finite = finite && std::isfinite(estimate[i]);
    trajectory_ += ',', io::append_number(trajectory_, estimate[i]);
  }
  for (Eigen::Index i = 0; i < state_columns_.size(); ++i) {
    finite = finite && std::isfinite(state_columns_[i]);
    trajectory_ += ',', io::append_number(trajectory_, state_columns_[i]);
  }
  if (!finite) {  // never written (the simulator ends such a run as diverged)
    trajectory_.resize(row_start);
    metrics_.resize(metrics_start);
    return;
  }
  trajectory_ += '\n';
  metrics_ += ',';
  io::append_number(metrics_, V);
  metrics_ += '\n';
  if (trajectory_.size() > kFlushBytes || metrics_.size() > kFlushBytes) flush();
}

void HomingCsvStream::on_state_columns(double, int, const Eigen::VectorXd& columns) {
  state_columns_ = columns;
}

void HomingCsvStream::flush() {
  trajectory_out_.write(trajectory_.data(), static_cast<std::streamsize>(trajectory_.size()));
  metrics_out_.write(metrics_.data(), static_cast<std::streamsize>(metrics_.size()));
  trajectory_.clear();
  metrics_.clear();
}

double estimated_csv_bytes(std::int64_t samples, std::int64_t rows_per_sample, int trajectory_columns,
                           int metrics_columns, std::int64_t metrics_rows_per_sample) {
  constexpr double kBytesPerNumber = 22.0;
  return static_cast<double>(samples) * kBytesPerNumber *
         (static_cast<double>(rows_per_sample) * trajectory_columns +
          static_cast<double>(metrics_rows_per_sample) * metrics_columns);
}

nlohmann::json to_json(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

nlohmann::json to_json_points(const Eigen::MatrixXd& columns) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index k = 0; k < columns.cols(); ++k) a.push_back(to_json(columns.col(k)));
  return a;
}

namespace {
nlohmann::json homing_gain_rows(const Eigen::MatrixXd& gain) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index r = 0; r < gain.rows(); ++r)
    rows.push_back(to_json((gain.row(r).array() + 0.0).matrix().transpose()));
  return rows;
}
}  // namespace

void add_integrator_json(nlohmann::json& out, const IntegratorCheck& check,
                         const SimulationOptions& options) {
  out["integrator"] = std::string(to_string(options.integrator));
  out["dt"] = options.dt;
  out["integrator_stable"] = check.stable;
  out["integrator_verdict"] = std::string(to_string(check.verdict));
  out["largest_stable_dt"] = std::isfinite(check.largest_stable_dt) ? nlohmann::json(check.largest_stable_dt)
                                                                    : nlohmann::json(nullptr);
}

std::string conditioning_warning(double condition_number) {
  return "anchors: cond(A^T A) = " + io::format_number(condition_number) + " > " +
         io::format_number(kIllConditionedAnchors) +
         ": nearly affinely dependent anchors; range errors are amplified by about sqrt(cond) = " +
         io::format_number(std::sqrt(condition_number));
}

namespace {
int severity(Verdict v) { return v == Verdict::stable ? 0 : v == Verdict::marginal ? 1 : 2; }
}  // namespace

std::optional<std::string> integrator_warning(const StabilityClassification& loop,
                                              const IntegratorCheck& check,
                                              const SimulationOptions& options) {
  // Only when the discretised loop the simulator runs is worse than the continuous one.
  if (loop.verdict == Verdict::unstable || loop.verdict == Verdict::unknown ||
      check.verdict == Verdict::unknown || severity(check.verdict) <= severity(loop.verdict))
    return std::nullopt;
  std::string text = "simulation: " + std::string(to_string(options.integrator)) +
                     " at dt = " + io::format_number(options.dt) + " makes the " +
                     std::string(to_string(loop.verdict)) + " linearised loop " +
                     std::string(to_string(check.verdict)) +
                     " (|R(dt lambda)| = " + io::format_number(check.worst_amplification) +
                     (check.verdict == Verdict::unstable ? " > 1" : " = 1") + "); ";
  if (check.largest_stable_dt > 0.0 && std::isfinite(check.largest_stable_dt)) {
    text += "the largest stable dt is " + io::format_number(check.largest_stable_dt) + " (use a smaller dt)";
  } else {
    text += "no dt is stable with " + std::string(to_string(options.integrator));
    if (options.integrator == Integrator::euler) {
      const IntegratorCheck rk4 = check_integrator(loop, Integrator::rk4, options.dt);
      if (rk4.largest_stable_dt > 0.0 && std::isfinite(rk4.largest_stable_dt))
        text += " (an eigenvalue on the imaginary axis); rk4 is stable for dt below " +
                io::format_number(rk4.largest_stable_dt);
    }
  }
  return text;
}

void apply_sampled_prediction(nlohmann::json& out, const SampledLoopPrediction& s) {
  nlohmann::json continuous{{"verdict", out.value("verdict", "")}};
  if (out.contains("eigenvalues")) continuous["eigenvalues"] = out["eigenvalues"];
  if (out.contains("polynomial_growth")) continuous["polynomial_growth"] = out["polynomial_growth"];
  nlohmann::json eig = nlohmann::json::array();
  for (const auto& z : s.eigenvalues) eig.push_back({z.real(), z.imag()});
  out["kind"] = "sampled";
  out["verdict"] = std::string(to_string(s.verdict));
  out["stable"] = s.verdict == Verdict::stable;
  out["polynomial_growth"] = false;  // the discrete test does not separate defective roots on |z| = 1
  out["eigenvalues"] = eig;
  out["continuous"] = continuous;
  const auto finite_or_null = [](double v) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
  };
  nlohmann::json sampled{{"period", s.period},
                         {"delay", s.delay},
                         {"spectral_radius", finite_or_null(s.spectral_radius)},
                         {"tolerance", s.tolerance},
                         {"lifted", s.note}};
  if (s.margins_computed) {
    sampled["largest_stable_period"] = finite_or_null(s.largest_stable_period);
    if (!std::isfinite(s.largest_stable_period)) sampled["period_search_limit"] = s.period_search_limit;
    sampled["largest_stable_delay"] =
        s.largest_stable_delay < 0 ? nlohmann::json(nullptr) : nlohmann::json(s.largest_stable_delay);
    sampled["delay_search_limit"] = s.delay_search_limit;
    sampled["delay_search_capped"] = s.delay_search_capped;
  }
  out["sampled"] = sampled;
}

std::vector<std::string> sampled_warnings(const SampledLoopPrediction& s) {
  if (s.verdict == Verdict::stable) return {};
  if (s.verdict == Verdict::unknown)
    return {"control: the sampled-data loop (period " + io::format_number(s.period) + " s, delay " +
            value_text(s.delay) +
            ") is not analysed, its verdict is unknown: " + s.note.substr(s.note.find("not computed"))};
  std::string text = "control: the sampled-data loop (period " + io::format_number(s.period) + " s, delay " +
                     value_text(s.delay) + ") is " + std::string(to_string(s.verdict)) +
                     " (spectral radius " + io::format_number(s.spectral_radius) + ")";
  if (s.margins_computed) {
    if (s.largest_stable_period > 0.0 && std::isfinite(s.largest_stable_period))
      text +=
          "; the largest stable period at this delay is " + io::format_number(s.largest_stable_period) + " s";
    if (s.largest_stable_delay >= 0)
      text += "; the largest stable delay at this period is " + value_text(s.largest_stable_delay);
    else
      text += "; no delay is stable at this period";
  }
  return {text};
}

nlohmann::json control_json(const SampledControl& control) {
  return {{"period", control.period}, {"delay", control.delay}};
}

std::vector<std::string> homing_warnings(const PreparedHoming& prepared, const SimulationOptions& options) {
  std::vector<std::string> out;
  const auto& estimator = prepared.problem.estimator;
  if (estimator.ill_conditioned()) out.push_back(conditioning_warning(estimator.gram_condition_number()));
  const IntegratorCheck check =
      check_integrator(prepared.prediction.stability, options.integrator, options.dt);
  if (!prepared.prediction.sampled)
    if (auto w = integrator_warning(prepared.prediction.stability, check, options))
      out.push_back(std::move(*w));
  if (prepared.prediction.sampled)
    for (auto& w : sampled_warnings(*prepared.prediction.sampled)) out.push_back(std::move(w));
  return out;
}

nlohmann::json prediction_json(const HomingPrediction& prediction, const std::vector<HomingAgent>& agents,
                               const SimulationOptions& options) {
  nlohmann::json eig = nlohmann::json::array();
  for (const auto& z : prediction.eigenvalues) eig.push_back({z.real(), z.imag()});
  nlohmann::json equilibria = nlohmann::json::array();
  for (const auto& a : agents) equilibria.push_back(to_json(a.equilibrium));
  nlohmann::json out{{"kind", "continuous"},
                     {"verdict", std::string(to_string(prediction.verdict))},
                     {"polynomial_growth", prediction.stability.polynomial_growth},
                     {"stable", prediction.stable},
                     {"eigenvalues", eig},
                     {"closed_loop_matrix", nlohmann::json::array()},
                     {"estimate_offset", to_json(prediction.estimate_offset)},
                     {"equilibrium", agents.size() == 1 ? equilibria[0] : equilibria}};
  for (Eigen::Index r = 0; r < prediction.closed_loop_matrix.rows(); ++r)
    out["closed_loop_matrix"].push_back(to_json(prediction.closed_loop_matrix.row(r).transpose()));
  add_integrator_json(out, check_integrator(prediction.stability, options.integrator, options.dt), options);
  if (!prediction.note.empty()) out["note"] = prediction.note;
  if (prediction.sampled) apply_sampled_prediction(out, *prediction.sampled);
  return out;
}

bool writes_agent_model(const AgentModel& model) { return !model.moves_as_commanded(); }

void add_range_faults_json(nlohmann::json& summary, const NoiseModel& noise) {
  if (!noise.has_range_faults()) return;
  if (summary.contains("noise")) {
    if (noise.dropout > 0.0) summary["noise"]["dropout"] = noise.dropout;
    if (noise.outlier_probability > 0.0)
      summary["noise"]["outliers"] = {{"probability", noise.outlier_probability},
                                      {"magnitude", {noise.outlier_low, noise.outlier_high}}};
  }
  if (summary.contains("prediction")) summary["prediction"]["scope"] = noise.prediction_scope();
}

bool has_waypoints(const std::vector<HomingAgent>& agents) {
  for (const auto& a : agents)
    if (!a.waypoints.empty()) return true;
  return false;
}

std::string waypoints_prediction_note() {
  return "the last waypoint of each agent: the loop matrix (C T^T) does not depend on the target, the "
         "equilibrium does";
}

nlohmann::json safety_json(const SafetySettings& settings, const SafetyResult& result) {
  const auto& f = settings.filter;
  nlohmann::json out = {
      {"radius", f.radius},
      {"gamma", f.gamma},
      {"margin", f.margin},
      {"margin_auto", settings.margin_auto},
      {"neighbours", f.neighbours},
      {"min_distance",
       std::isfinite(result.min_distance) ? nlohmann::json(result.min_distance) : nlohmann::json(nullptr)},
      {"collisions", result.collisions},
      {"boundary_exits", result.boundary_exits},
      {"infeasible_steps", result.infeasible_steps},
      {"active_fraction", result.active_fraction},
      {"deadlocked", result.deadlocked},
      {"deadlock",
       {{"time", settings.deadlock_time},
        {"speed", settings.deadlock_speed},
        {"sidestep", settings.sidestep}}}};
  if (f.has_boundary()) out["boundary"] = {to_json(f.lower), to_json(f.upper)};
  return out;
}

std::string safety_prediction_note() {
  return "safety: the barrier filter changes the command only where a row is active (a pair within reach "
         "of 2 (radius + margin), or a wall); the prediction is local: it describes the loop while no row is "
         "active, and says nothing of the detours, stops and deadlocks the filter causes";
}

nlohmann::json homing_summary(const Scenario& scenario, const PreparedHoming& prepared,
                              const HomingResult& result) {
  nlohmann::json agents = nlohmann::json::array();
  for (std::size_t k = 0; k < prepared.agents.size(); ++k) {
    const auto& a = prepared.agents[k];
    const auto& r = result.agents[k];
    agents.push_back({{"start", to_json(a.start)},
                      {"target", to_json(a.target)},
                      {"equilibrium", to_json(a.equilibrium)},
                      {"final", to_json(r.final_position)},
                      {"final_V", r.final_V},
                      {"status", std::string(to_string(r.status))},
                      {"steps", r.steps}});
    if (body_has_heading(prepared.problem.model))
      agents.back()["heading"] = a.heading * (180.0 / std::numbers::pi);
    if (!a.waypoints.empty()) {
      // target / equilibrium: the last waypoint's (the prediction's); final_V is to the one in force at the
      // end.
      nlohmann::json waypoints = nlohmann::json::array();
      for (const auto& wp : a.waypoints)
        waypoints.push_back(
            {{"t", wp.t}, {"target", to_json(wp.target)}, {"equilibrium", to_json(wp.equilibrium)}});
      agents.back()["waypoints"] = waypoints;
      const auto& now = a.waypoints[static_cast<std::size_t>(r.waypoint)];
      agents.back()["in_force"] = {{"waypoint", r.waypoint},
                                   {"target", to_json(now.target)},
                                   {"equilibrium", to_json(now.equilibrium)}};
    }
  }
  nlohmann::json out = {
      {"task", "homing"},
      {"scenario", scenario.source},
      {"status", std::string(to_string(result.status))},
      {"steps", result.steps},
      {"time", io::rounded_time(result.time)},
      {"seed", scenario.seed},
      {"dimension", scenario.homing().dimension()},
      {"noise",
       {{"model", scenario.homing().noise.name()}, {"magnitude", scenario.homing().noise.magnitude}}},
      {"controller",
       {{"gain", homing_gain_rows(scenario.homing().gain)},
        {"pairs", prepared.problem.estimator.pair_set().describe()},
        {"pair_count", prepared.problem.estimator.pair_count()}}},
      {"anchor_condition_number", prepared.problem.estimator.gram_condition_number()},
      // Where the anchors really are (a = T ã + r): what `dcoupling view` draws.
      {"anchors", to_json_points(prepared.problem.true_anchors)},
      {"prediction", prediction_json(prepared.prediction, prepared.agents, scenario.simulation)},
      {"warnings", homing_warnings(prepared, scenario.simulation)},
      {"agents", agents}};
  if (writes_agent_model(prepared.problem.model))
    out["agent_model"] = agent_model_json(prepared.problem.model);
  if (has_waypoints(prepared.agents)) out["prediction"]["target"] = waypoints_prediction_note();
  add_range_faults_json(out, scenario.homing().noise);
  if (prepared.problem.control.sampled()) out["control"] = control_json(prepared.problem.control);
  if (prepared.problem.safety && result.safety) {
    out["safety"] = safety_json(*prepared.problem.safety, *result.safety);
    out["prediction"]["safety"] = safety_prediction_note();
  }
  return out;
}

}  // namespace dcoupling::scenario
