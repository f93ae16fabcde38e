#pragma once
/// Internals of `dcoupling run` / `check` and the Python bindings: the summary.json builders and
/// the warnings they share, as nlohmann::json. Not installed and not API (the installed io API
/// writes summaries through the CSV streams and `run`; see docs/architecture.md "Installed API").
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "dcoupling/scenario/formation_output.hpp"
#include "dcoupling/scenario/homing_output.hpp"

namespace dcoupling::scenario {

// ---- homing (src/scenario/homing_output.cpp) ----

nlohmann::json to_json(const Eigen::VectorXd& v);
nlohmann::json to_json_points(const Eigen::MatrixXd& columns);
/// A matrix as JSON rows (src/scenario/formation_law_keys.cpp); adding +0.0 writes the -0 entries of
/// alpha I as 0.
nlohmann::json matrix_rows(const Eigen::MatrixXd& m);
/// The integrator check's fields (`integrator`, `dt`, `integrator_stable`, `integrator_verdict`
/// (the discretised loop's), `largest_stable_dt`, null when every dt is stable) merged into `out`.
void add_integrator_json(nlohmann::json& out, const IntegratorCheck& check, const SimulationOptions& options);
/// summary.json's `prediction` (the one conversion; `check` uses it too): verdict, stable,
/// polynomial_growth, eigenvalues, closed_loop_matrix, estimate_offset, equilibrium, integrator.
nlohmann::json prediction_json(const HomingPrediction& prediction, const std::vector<HomingAgent>& agents,
                               const SimulationOptions& options);
/// What `run` and `check` warn about (stderr, and summary.json `warnings`): ill-conditioned
/// anchors (cond(A^T A) > kIllConditionedAnchors), a stable loop the integrator destabilises at dt.
std::vector<std::string> homing_warnings(const PreparedHoming& prepared, const SimulationOptions& options);
/// The wording shared by both tasks.
std::string conditioning_warning(double condition_number);
/// Sampled data: `prediction` becomes kind "sampled": verdict, stable and eigenvalues are
/// the lifted loop's; the continuous ones move to `continuous`; `sampled` holds period,
/// delay, spectral radius and the largest stable period and delay (null: unbounded within
/// the search; the limit searched is given).
void apply_sampled_prediction(nlohmann::json& prediction, const SampledLoopPrediction& sampled);
/// The sampled loop is unstable or marginal (nothing when stable).
std::vector<std::string> sampled_warnings(const SampledLoopPrediction& sampled);
/// summary.json's `control` ({period, delay}); written only when sampled.
nlohmann::json control_json(const SampledControl& control);
/// When the discretised loop (`check`, the simulator's integrator at dt) is worse than the
/// continuous `loop` (stable -> marginal or unstable, marginal -> unstable): what happens and
/// the largest stable dt (for Euler on the imaginary axis: none, and RK4's).
std::optional<std::string> integrator_warning(const StabilityClassification& loop,
                                              const IntegratorCheck& check, const SimulationOptions& options);
/// summary.json's `agent_model` (dynamics and the keys it reads); written only when the
/// model is not the default unsaturated single integrator, so default runs keep their bytes.
bool writes_agent_model(const AgentModel& model);
nlohmann::json agent_model_json(const AgentModel& model);
/// `dcoupling check`'s lines of the body: "  agent model <name>, <its keys>" and its prediction.
void write_agent_model_check(const AgentModel& model, std::ostream& os);
/// Dropouts and outliers: adds noise.dropout / noise.outliers to summary["noise"] and the
/// prediction's "scope" (the prediction is for the noise-free loop); nothing without them,
/// so such summaries keep their bytes.
void add_range_faults_json(nlohmann::json& summary, const NoiseModel& noise);
/// agents[].waypoints: any agent has a time-varying target; the prediction's wording for it.
bool has_waypoints(const std::vector<HomingAgent>& agents);
std::string waypoints_prediction_note();
/// summary.json's `safety` (docs/scenarios.md): the settings (radius, gamma, margin and
/// whether it was auto, neighbours, boundary) and the episode's record; nothing without one.
nlohmann::json safety_json(const SafetySettings& settings, const SafetyResult& result);
/// `check`'s words on the filter: it makes the prediction local (the linear loop holds while
/// no barrier row is active).
std::string safety_prediction_note();
nlohmann::json homing_summary(const Scenario& scenario, const PreparedHoming& prepared,
                              const HomingResult& result);

// ---- formation (src/scenario/formation_output.cpp, src/scenario/formation_law_keys.cpp) ----

/// A formation scenario's `controller:` as the file spells it, read and checked: {"law": name,
/// its keys} (matrices as rows, pairs and edges as lists [i, j]); each law writes its own keys.
nlohmann::json law_parameters_json(const FormationLawParameters& law);
/// `pairs:` as a scenario spells it: "all", "reference", {"reference": r} or [[i, j], ...].
nlohmann::json pair_set_json(const PairSet& pairs);

nlohmann::json formation_controller_json(const FormationProblem& problem);
/// The law's lines of `dcoupling check` (gain, pairs or edges, conditioning or rigidity).
std::string law_check_text(const FormationLawVariant& law);
nlohmann::json linearization_json(const FormationLinearization& linearization);
/// `prediction` when nothing was computed: verdict `unknown`, stable false, and the reason.
nlohmann::json unknown_formation_prediction_json(const FormationProblem& problem);
/// summary.json's `prediction` for a formation (the one conversion; `check` uses it too):
/// the deciding verdict (at the rotated start's equilibrium R X_eq + r when the start is
/// rotated, else at X_eq), `stable`, `polynomial_growth`, `at`, the integrator check, and
/// `at_start` (that linearisation and its `equilibrium`) when the start is rotated;
/// 2-D: `start_rotation` (degrees) and `stable_rotation_band` ([lower, upper] degrees; when
/// absent, `stable_rotation_band_note` says why).
nlohmann::json formation_prediction_json(const FormationPrediction& prediction,
                                         const SimulationOptions& options);
/// "[lower, upper] deg" of a computed band (3 decimals).
std::string rotation_band_text(const StableRotationBand& band);
/// The start within kRotationBandWarningDegrees of an end of the stable rotation band, or outside it.
std::vector<std::string> rotation_band_warnings(const FormationPrediction& prediction);
/// Ill-conditioned X_eq (distance-coupled), a stable loop the integrator destabilises, the
/// start near an end of (or outside) the stable rotation band.
std::vector<std::string> formation_warnings(const FormationProblem& problem,
                                            const std::optional<FormationPrediction>& prediction,
                                            const SimulationOptions& options);
nlohmann::json formation_summary(const Scenario& scenario, const FormationProblem& problem,
                                 const Eigen::MatrixXd& start, const FormationResult& result,
                                 const std::optional<FormationPrediction>& prediction);

}  // namespace dcoupling::scenario
