#include "dcoupling/scenario/formation_output.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <numbers>

#include "agent_body_keys.hpp"
#include "dcoupling/geometry/distance_error.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/scenario/detail/summary_json.hpp"
#include "dcoupling/scenario/homing_output.hpp"
#include "formation_law_keys.hpp"

namespace dcoupling::scenario {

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
  io::append_time(time, t);
  for (Eigen::Index k = 0; k < positions.cols(); ++k) {
    std::string& rows = agent_rows_[static_cast<std::size_t>(k)];
    rows += time;
    rows += ',';
    rows += value_text(k);
    for (Eigen::Index i = 0; i < positions.rows(); ++i) rows += ',', io::append_number(rows, positions(i, k));
    if (with_estimates_ && estimates)
      for (Eigen::Index i = 0; i < estimates->rows(); ++i)
        rows += ',', io::append_number(rows, (*estimates)(i, k));
    if (state_columns_.cols() == positions.cols())
      for (Eigen::Index i = 0; i < state_columns_.rows(); ++i)
        rows += ',', io::append_number(rows, state_columns_(i, k));
    rows += '\n';
  }
  metrics_ += time;
  metrics_ += ',';
  io::append_number(metrics_, W);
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
  const std::string header = trajectory_header(dimension, with_estimates, state_columns);
  std::memcpy(reserve_trajectory(header.size()), header.data(), header.size());
  used_ += header.size();
  metrics_ = "t,W\n";
}

char* FormationCsvStream::reserve_trajectory(std::size_t bytes) {
  // What one write hands to the stream: small enough to stay in the L2 cache between the
  // formatting and the kernel's copy, and few pages to fault in (1 MiB cost ~300 page faults).
  constexpr std::size_t kBlock = std::size_t{1} << 16;
  if (used_ + bytes <= capacity_) return trajectory_.get() + used_;
  flush();
  if (bytes > capacity_) {  // a sample larger than the block: a buffer that holds it
    capacity_ = std::max(bytes, kBlock + kBlock / 4);
    trajectory_.reset(new char[capacity_]);
  }
  return trajectory_.get();
}

void FormationCsvStream::on_sample(double t, const Eigen::MatrixXd& positions,
                                   const Eigen::MatrixXd* estimates, double W) {
  // Non-finite samples are never written (the simulator ends such a run as diverged).
  if (!std::isfinite(W) || !positions.allFinite() ||
      (with_estimates_ && estimates && !estimates->allFinite()) || !state_columns_.allFinite())
    return;
  char time[io::kMaxNumberChars] = {};
  const auto time_length = static_cast<std::size_t>(io::write_number(time, io::rounded_time(t)) - time);
  const bool with_state = state_columns_.cols() == positions.cols();
  const Eigen::Index numbers = positions.rows() + (with_estimates_ && estimates ? estimates->rows() : 0) +
                               (with_state ? state_columns_.rows() : 0);
  // Each row at most: time, the agent index (20 digits), each number with its comma, the newline.
  const std::size_t row_bytes =
      time_length + 1 + 20 + static_cast<std::size_t>(numbers) * (1 + io::kMaxNumberChars) + 1;
  char* p = reserve_trajectory(row_bytes * static_cast<std::size_t>(positions.cols()));
  char* const begin = p;
  for (Eigen::Index k = 0; k < positions.cols(); ++k) {
    std::memcpy(p, time, io::kMaxNumberChars);  // a fixed-size copy, no call; the row's other bytes follow
    p += time_length;
    *p++ = ',';
    p = std::to_chars(p, p + 20, k).ptr;
    for (Eigen::Index i = 0; i < positions.rows(); ++i) *p++ = ',', p = io::write_number(p, positions(i, k));
    if (with_estimates_ && estimates)
      for (Eigen::Index i = 0; i < estimates->rows(); ++i)
        *p++ = ',', p = io::write_number(p, (*estimates)(i, k));
    if (with_state)
      for (Eigen::Index i = 0; i < state_columns_.rows(); ++i)
        *p++ = ',', p = io::write_number(p, state_columns_(i, k));
    *p++ = '\n';
  }
  used_ += static_cast<std::size_t>(p - begin);
  metrics_.append(time, time_length);
  metrics_ += ',';
  io::append_number(metrics_, W);
  metrics_ += '\n';
}

void FormationCsvStream::flush() {
  trajectory_out_.write(trajectory_.get(), static_cast<std::streamsize>(used_));
  metrics_out_.write(metrics_.data(), static_cast<std::streamsize>(metrics_.size()));
  used_ = 0;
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
    out["eigenvalues_listed"] = "the " + value_text(lin.eigenvalues.size()) + " rightmost of " +
                                value_text(lin.eigenvalue_count) +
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
  if (prediction.start_rotation_deg) out["start_rotation"] = *prediction.start_rotation_deg;
  const StableRotationBand& band = prediction.rotation_band;
  if (band.computed)
    out["stable_rotation_band"] = {band.lower_deg, band.upper_deg};
  else  // absent, and why (summary.json holds no null)
    out["stable_rotation_band_note"] = band.note;
  return out;
}

std::string rotation_band_text(const StableRotationBand& band) {
  char text[96];
  std::snprintf(text, sizeof text, "[%.3f, %.3f] deg", band.lower_deg, band.upper_deg);
  return text;
}

std::vector<std::string> rotation_band_warnings(const FormationPrediction& prediction) {
  const StableRotationBand& band = prediction.rotation_band;
  if (!band.computed || band.full_circle || !prediction.start_rotation_deg) return {};
  const double theta = *prediction.start_rotation_deg, margin = band.margin_deg(theta);
  if (margin >= kRotationBandWarningDegrees) return {};
  char at[64];
  std::snprintf(at, sizeof at, "%.3f deg", theta);
  char by[64];
  std::snprintf(by, sizeof by, "%.3f deg", std::abs(margin));
  const std::string where =
      "the start's rotation " + std::string(at) + " (X(0) ~ R(theta) X_eq + r, Kabsch) ";
  if (margin <= 0.0)
    return {where + "lies " + by + " outside the band of stable rotations " + rotation_band_text(band) +
            " of the equilibrium R(theta) X_eq: the loop at the equilibrium the start meets is not stable"};
  return {where + "is within " + by + " of an end of the band of stable rotations " +
          rotation_band_text(band) +
          ": the group's rotation is neutral, so a disturbance that turns it by that much makes the loop "
          "unstable"};
}

std::vector<std::string> formation_warnings(const FormationProblem& problem,
                                            const std::optional<FormationPrediction>& prediction,
                                            const SimulationOptions& options) {
  std::vector<std::string> out;
  if (const FormationEstimator* estimates = law_estimates(problem.controller))
    if (estimates->estimator().ill_conditioned())
      out.push_back(conditioning_warning(estimates->estimator().gram_condition_number()));
  if (!prediction) out.push_back("prediction: unknown, " + linearization_skipped_reason(problem.controller));
  if (prediction && !prediction->sampled)
    if (auto w = integrator_warning(prediction->deciding().stability, prediction->integrator, options))
      out.push_back(std::move(*w));
  if (prediction && prediction->sampled)
    for (auto& w : sampled_warnings(*prediction->sampled)) out.push_back(std::move(w));
  if (prediction)
    for (auto& w : rotation_band_warnings(*prediction)) out.push_back(std::move(w));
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
                     {"time", io::rounded_time(result.time)},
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
    if (body_has_heading(problem.model)) {
      nlohmann::json headings = nlohmann::json::array();
      for (Eigen::Index k = 0; k < problem.agent_count(); ++k)
        headings.push_back(problem.start_headings.size()
                               ? problem.start_headings[k] * (180.0 / std::numbers::pi)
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
          "the last shape of formation_schedule (t = " + io::format_number(problem.schedule.back().t) + ")";
  }
  out["warnings"] = formation_warnings(problem, prediction, scenario.simulation);
  add_range_faults_json(out, f.noise);
  if (problem.control.sampled()) out["control"] = control_json(problem.control);
  if (problem.safety && result.safety) {
    out["safety"] = safety_json(*problem.safety, *result.safety);
    out["prediction"]["safety"] = safety_prediction_note();
  }
  return out;
}

}  // namespace dcoupling::scenario
