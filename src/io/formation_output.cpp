#include "dcoupling/io/formation_output.hpp"

#include <cmath>

#include "dcoupling/geometry/distance_error.hpp"
#include "dcoupling/io/detail/summary_json.hpp"
#include "dcoupling/io/homing_output.hpp"
#include "dcoupling/io/number_format.hpp"
#include "formation_law_keys.hpp"

namespace dcoupling::io {

FormationCsvRecorder::FormationCsvRecorder(int dimension, bool with_estimates,
                                           const std::vector<std::string>& state_columns)
    : with_estimates_(with_estimates),
      trajectory_header_(trajectory_header(dimension, with_estimates, state_columns)) {
  metrics_ = "t,W\n";
}

void FormationCsvRecorder::on_sample(double t, const Eigen::MatrixXd& positions,
                                     const Eigen::MatrixXd* estimates, double W) {
  if (agent_rows_.size() < static_cast<std::size_t>(positions.cols()))
    agent_rows_.resize(static_cast<std::size_t>(positions.cols()));
  std::string time;
  append_time(time, t);
  for (Eigen::Index k = 0; k < positions.cols(); ++k) {
    std::string& rows = agent_rows_[static_cast<std::size_t>(k)];
    rows += time;
    rows += ',';
    rows += std::to_string(k);
    for (Eigen::Index i = 0; i < positions.rows(); ++i) rows += ',', append_number(rows, positions(i, k));
    if (with_estimates_ && estimates)
      for (Eigen::Index i = 0; i < estimates->rows(); ++i)
        rows += ',', append_number(rows, (*estimates)(i, k));
    if (state_columns_.cols() == positions.cols())
      for (Eigen::Index i = 0; i < state_columns_.rows(); ++i)
        rows += ',', append_number(rows, state_columns_(i, k));
    rows += '\n';
  }
  metrics_ += time;
  metrics_ += ',';
  append_number(metrics_, W);
  metrics_ += '\n';
}

std::string FormationCsvRecorder::trajectory_csv() const {
  std::size_t size = trajectory_header_.size();
  for (const auto& rows : agent_rows_) size += rows.size();
  std::string out;
  out.reserve(size);
  out += trajectory_header_;
  for (const auto& rows : agent_rows_) out += rows;
  return out;
}

FormationCsvStream::FormationCsvStream(std::ostream& trajectory, std::ostream& metrics, int dimension,
                                       bool with_estimates, const std::vector<std::string>& state_columns)
    : trajectory_out_(trajectory), metrics_out_(metrics), with_estimates_(with_estimates) {
  trajectory_ = trajectory_header(dimension, with_estimates, state_columns);
  metrics_ = "t,W\n";
}

void FormationCsvStream::on_sample(double t, const Eigen::MatrixXd& positions,
                                   const Eigen::MatrixXd* estimates, double W) {
  // Non-finite samples are never written (the simulator ends such a run as diverged).
  if (!std::isfinite(W) || !positions.allFinite() ||
      (with_estimates_ && estimates && !estimates->allFinite()) || !state_columns_.allFinite())
    return;
  std::string time;
  append_time(time, t);
  for (Eigen::Index k = 0; k < positions.cols(); ++k) {
    trajectory_ += time;
    trajectory_ += ',';
    trajectory_ += std::to_string(k);
    for (Eigen::Index i = 0; i < positions.rows(); ++i)
      trajectory_ += ',', append_number(trajectory_, positions(i, k));
    if (with_estimates_ && estimates)
      for (Eigen::Index i = 0; i < estimates->rows(); ++i)
        trajectory_ += ',', append_number(trajectory_, (*estimates)(i, k));
    if (state_columns_.cols() == positions.cols())
      for (Eigen::Index i = 0; i < state_columns_.rows(); ++i)
        trajectory_ += ',', append_number(trajectory_, state_columns_(i, k));
    trajectory_ += '\n';
  }
  metrics_ += time;
  metrics_ += ',';
  append_number(metrics_, W);
  metrics_ += '\n';
  if (trajectory_.size() > (1u << 20)) flush();
}

void FormationCsvStream::flush() {
  trajectory_out_.write(trajectory_.data(), static_cast<std::streamsize>(trajectory_.size()));
  metrics_out_.write(metrics_.data(), static_cast<std::streamsize>(metrics_.size()));
  trajectory_.clear();
  metrics_.clear();
}

nlohmann::json formation_controller_json(const FormationProblem& problem) {
  nlohmann::json out{{"law", std::string(problem.law_name())}};
  write_law_summary(problem.controller, out);
  return out;
}

nlohmann::json linearization_json(const FormationLinearization& lin) {
  nlohmann::json eig = nlohmann::json::array();
  for (const auto& z : lin.eigenvalues) eig.push_back({z.real(), z.imag()});
  nlohmann::json out{{"rigid_modes", lin.rigid_modes},
                     {"largest_transverse_real_part", lin.largest_transverse_real_part},
                     {"locally_stable", lin.locally_stable},
                     {"marginal", lin.marginal},
                     {"verdict", std::string(to_string(lin.verdict))},
                     {"polynomial_growth", lin.stability.polynomial_growth},
                     {"eigenvalues", eig}};
  if (lin.reduced) {
    out["eigenvalue_count"] = lin.eigenvalue_count;
    out["eigenvalues_listed"] = "the " + std::to_string(lin.eigenvalues.size()) + " rightmost of " +
                                std::to_string(lin.eigenvalue_count) +
                                ", rigid motions set aside (reduced: affine fields and I (x) C L(Y))";
  }
  return out;
}

nlohmann::json unknown_formation_prediction_json(const FormationProblem& problem) {
  return {{"kind", "continuous"},
          {"verdict", std::string(to_string(Verdict::unknown))},
          {"stable", false},
          {"reason", linearization_skipped_reason(problem.controller)}};
}

nlohmann::json formation_prediction_json(const FormationPrediction& prediction,
                                         const SimulationOptions& options) {
  const FormationLinearization& deciding = prediction.deciding();
  nlohmann::json out{{"kind", "continuous"},
                     {"verdict", std::string(to_string(deciding.verdict))},
                     {"stable", deciding.verdict == Verdict::stable},
                     {"polynomial_growth", deciding.stability.polynomial_growth},
                     {"at", prediction.at_start ? "start_equilibrium" : "target"},
                     {"largest_transverse_real_part", deciding.largest_transverse_real_part}};
  add_integrator_json(out, prediction.integrator, options);
  out["at_target"] = {{"verdict", std::string(to_string(prediction.at_target.verdict))},
                      {"polynomial_growth", prediction.at_target.stability.polynomial_growth}};
  if (prediction.at_start) {
    out["at_start"] = linearization_json(*prediction.at_start);
    out["at_start"]["equilibrium"] = to_json_points(prediction.start_equilibrium);
  }
  if (prediction.sampled) apply_sampled_prediction(out, *prediction.sampled);
  return out;
}

std::vector<std::string> formation_warnings(const FormationProblem& problem,
                                            const std::optional<FormationPrediction>& prediction,
                                            const SimulationOptions& options) {
  std::vector<std::string> out;
  if (const auto* dc = std::get_if<DistanceCoupledFormation>(&problem.controller))
    if (dc->estimator().ill_conditioned())
      out.push_back(conditioning_warning(dc->estimator().gram_condition_number()));
  if (!prediction) out.push_back("prediction: unknown, " + linearization_skipped_reason(problem.controller));
  if (prediction && !prediction->sampled)
    if (auto w = integrator_warning(prediction->deciding().stability, prediction->integrator, options))
      out.push_back(std::move(*w));
  if (prediction && prediction->sampled)
    for (auto& w : sampled_warnings(*prediction->sampled)) out.push_back(std::move(w));
  return out;
}

nlohmann::json formation_summary(const Scenario& scenario, const FormationProblem& problem,
                                 const Eigen::MatrixXd& start, const FormationResult& result,
                                 const std::optional<FormationPrediction>& prediction) {
  const FormationScenario& f = scenario.formation();
  nlohmann::json out{{"task", "formation"},
                     {"scenario", scenario.source},
                     {"law", std::string(problem.law_name())},
                     {"status", std::string(to_string(result.status))},
                     {"steps", result.steps},
                     {"time", rounded_time(result.time)},
                     {"seed", scenario.seed},
                     {"dimension", problem.dimension()},
                     {"agents", problem.agent_count()},
                     {"noise", {{"model", f.noise.name()}, {"magnitude", f.noise.magnitude}}},
                     {"controller", formation_controller_json(problem)},
                     {"initial_W", result.initial_W},
                     {"final_W", result.final_W},
                     {"max_distance_error",
                      max_distance_error(result.final_positions, problem.target_in_force(result.shape))},
                     {"target", to_json_points(problem.target_in_force(result.shape))},
                     {"start", to_json_points(start)},
                     {"final", to_json_points(result.final_positions)},
                     {"aligned", to_json_points(result.aligned)},
                     {"alignment",
                      {{"rotation", matrix_rows(result.alignment.rotation)},
                       {"translation", to_json(result.alignment.translation)},
                       {"rmsd", result.alignment.rmsd}}}};
  if (writes_agent_model(problem.model)) {
    out["agent_model"] = agent_model_json(problem.model);
    if (problem.model.dynamics == AgentDynamics::unicycle) {
      nlohmann::json headings = nlohmann::json::array();
      for (Eigen::Index k = 0; k < problem.agent_count(); ++k)
        headings.push_back(problem.start_headings.size()
                               ? problem.start_headings[k] * (180.0 / 3.14159265358979323846)
                               : 0.0);
      out["start_heading"] = headings;
    }
  }
  if (prediction) {
    out["linearization"] = linearization_json(prediction->at_target);
    out["prediction"] = formation_prediction_json(*prediction, scenario.simulation);
    if (const std::string note = problem.model.prediction_note(); !note.empty())
      out["prediction"]["note"] = note;
  } else {
    out["prediction"] = unknown_formation_prediction_json(problem);
  }
  if (!problem.schedule.empty()) {
    // W, final_W, target and alignment are to the shape in force at the end; the prediction is the last
    // shape's.
    nlohmann::json shapes = nlohmann::json::array();
    for (std::size_t i = 0; i < problem.schedule.size(); ++i)
      shapes.push_back({{"t", problem.schedule[i].t},
                        {"formation", to_json_points(problem.target_in_force(static_cast<int>(i)))}});
    out["formation_schedule"] = shapes;
    out["shape_in_force"] = result.shape;
    if (out.contains("prediction"))
      out["prediction"]["target"] =
          "the last shape of formation_schedule (t = " + format_number(problem.schedule.back().t) + ")";
  }
  out["warnings"] = formation_warnings(problem, prediction, scenario.simulation);
  add_range_faults_json(out, f.noise);
  if (problem.control.sampled()) out["control"] = control_json(problem.control);
  return out;
}

}  // namespace dcoupling::io
