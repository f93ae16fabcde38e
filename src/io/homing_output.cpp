#include "dcoupling/io/homing_output.hpp"

#include <cmath>

#include "dcoupling/io/number_format.hpp"

namespace dcoupling::io {

std::string coordinate_header(int dimension, const std::string& prefix) {
  static const char* names[] = {"x", "y", "z"};
  std::string out;
  for (int i = 0; i < dimension; ++i) {
    if (i) out += ',';
    out += prefix + (dimension <= 3 ? std::string(names[i]) : "x" + std::to_string(i + 1));
  }
  return out;
}

HomingCsvRecorder::HomingCsvRecorder(int dimension)
    : trajectory_header_("t,agent," + coordinate_header(dimension) + "," + coordinate_header(dimension, "est_") + "\n") {}

void HomingCsvRecorder::on_sample(double t, int agent, const Eigen::VectorXd& position,
                                  const Eigen::VectorXd& estimate, double V) {
  if (agent >= static_cast<int>(agents_.size())) agents_.resize(static_cast<std::size_t>(agent) + 1);
  AgentRows& rows = agents_[static_cast<std::size_t>(agent)];
  const std::string prefix = format_number(t) + "," + std::to_string(agent);
  rows.trajectory += prefix;
  for (Eigen::Index i = 0; i < position.size(); ++i) rows.trajectory += ',', append_number(rows.trajectory, position[i]);
  for (Eigen::Index i = 0; i < estimate.size(); ++i) rows.trajectory += ',', append_number(rows.trajectory, estimate[i]);
  rows.trajectory += '\n';
  rows.metrics += prefix + ",";
  append_number(rows.metrics, V);
  rows.metrics += '\n';
}

std::string HomingCsvRecorder::trajectory_csv() const {
  std::string out = trajectory_header_;
  for (const auto& a : agents_) out += a.trajectory;
  return out;
}

std::string HomingCsvRecorder::metrics_csv() const {
  std::string out = "t,agent,V\n";
  for (const auto& a : agents_) out += a.metrics;
  return out;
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

void add_integrator_json(nlohmann::json& out, const IntegratorCheck& check, const SimulationOptions& options) {
  out["integrator"] = std::string(to_string(options.integrator));
  out["dt"] = options.dt;
  out["integrator_stable"] = check.stable;
  out["largest_stable_dt"] =
      std::isfinite(check.largest_stable_dt) ? nlohmann::json(check.largest_stable_dt) : nlohmann::json(nullptr);
}

std::string conditioning_warning(double condition_number) {
  return "anchors: cond(A^T A) = " + format_number(condition_number) + " > " + format_number(kIllConditionedAnchors) +
         ": nearly affinely dependent anchors; range errors are amplified by about sqrt(cond) = " +
         format_number(std::sqrt(condition_number));
}

std::string integrator_warning(const IntegratorCheck& check, const SimulationOptions& options) {
  std::string text = "simulation: " + std::string(to_string(options.integrator)) + " at dt = " +
                     format_number(options.dt) + " makes the stable linearised loop unstable (|R(dt lambda)| = " +
                     format_number(check.worst_amplification) + " >= 1); ";
  if (check.largest_stable_dt > 0.0 && std::isfinite(check.largest_stable_dt))
    text += "the largest stable dt is " + format_number(check.largest_stable_dt) + " (use a smaller dt)";
  else
    text += "no dt is stable";
  return text;
}

std::vector<std::string> homing_warnings(const PreparedHoming& prepared, const SimulationOptions& options) {
  std::vector<std::string> out;
  const auto& estimator = prepared.problem.estimator;
  if (estimator.ill_conditioned()) out.push_back(conditioning_warning(estimator.gram_condition_number()));
  const IntegratorCheck check = check_integrator(prepared.prediction.stability, options.integrator, options.dt);
  if (prepared.prediction.verdict == Verdict::stable && !check.stable) out.push_back(integrator_warning(check, options));
  return out;
}

nlohmann::json prediction_json(const HomingPrediction& prediction, const std::vector<HomingAgent>& agents,
                               const SimulationOptions& options) {
  nlohmann::json eig = nlohmann::json::array();
  for (const auto& z : prediction.eigenvalues) eig.push_back({z.real(), z.imag()});
  nlohmann::json equilibria = nlohmann::json::array();
  for (const auto& a : agents) equilibria.push_back(to_json(a.equilibrium));
  nlohmann::json out{{"verdict", std::string(to_string(prediction.verdict))},
                     {"polynomial_growth", prediction.stability.polynomial_growth},
                     {"stable", prediction.stable},
                     {"eigenvalues", eig},
                     {"closed_loop_matrix", nlohmann::json::array()},
                     {"estimate_offset", to_json(prediction.estimate_offset)},
                     {"equilibrium", agents.size() == 1 ? equilibria[0] : equilibria}};
  for (Eigen::Index r = 0; r < prediction.closed_loop_matrix.rows(); ++r)
    out["closed_loop_matrix"].push_back(to_json(prediction.closed_loop_matrix.row(r).transpose()));
  add_integrator_json(out, check_integrator(prediction.stability, options.integrator, options.dt), options);
  return out;
}

nlohmann::json homing_summary(const Scenario& scenario, const PreparedHoming& prepared, const HomingResult& result) {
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
  }
  return {{"task", "homing"},
          {"scenario", scenario.source},
          {"status", std::string(to_string(result.status))},
          {"steps", result.steps},
          {"time", result.time},
          {"seed", scenario.seed},
          {"dimension", scenario.homing.dimension()},
          {"anchor_condition_number", prepared.problem.estimator.gram_condition_number()},
          {"prediction", prediction_json(prepared.prediction, prepared.agents, scenario.simulation)},
          {"warnings", homing_warnings(prepared, scenario.simulation)},
          {"agents", agents}};
}

}  // namespace dcoupling::io
