#pragma once
/// Writers for `dcoupling run` on a homing scenario: trajectory.csv, metrics.csv, summary.json.
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "dcoupling/io/scenario.hpp"
#include "dcoupling/sim/homing_scenario.hpp"

namespace dcoupling::io {

/// Coordinate column names: x,y (2-D), x,y,z (3-D), x1..xn otherwise; `prefix` is prepended.
std::string coordinate_header(int dimension, const std::string& prefix = "");

/// One recorded sample of one agent.
struct HomingSample {
  double t = 0.0;
  Eigen::VectorXd position, estimate;
  double V = 0.0;
  Eigen::VectorXd state_columns;  ///< the agent model's extra columns (empty for the single integrator)
};

/// Keeps the recorded samples as numbers, per agent in time order (what the experiments
/// compute from), and writes them as CSV text (trajectory: t,agent,<coords>,est_<coords>;
/// metrics: t,agent,V) grouped by agent (agent 0's rows first, each agent's in time order),
/// so each agent's path is one contiguous block for plotting.
class HomingCsvRecorder : public HomingObserver {
 public:
  /// state_columns: the agent model's extra columns (AgentModel::state_column_names), last.
  explicit HomingCsvRecorder(int dimension, const std::vector<std::string>& state_columns = {});
  void on_sample(double t, int agent, const Eigen::VectorXd& position, const Eigen::VectorXd& estimate,
                 double V) override;
  void on_state_columns(double t, int agent, const Eigen::VectorXd& columns) override;
  /// samples()[k]: agent k's samples in time order.
  const std::vector<std::vector<HomingSample>>& samples() const { return agents_; }
  std::string trajectory_csv() const;
  /// The trajectory rows without the header; every row's agent column reads `agent_label`
  /// when given (runs of one agent gathered into one file).
  std::string trajectory_rows(std::optional<int> agent_label = std::nullopt) const;
  std::string metrics_csv() const;

 private:
  std::string trajectory_header_;
  std::vector<std::vector<HomingSample>> agents_;
  Eigen::VectorXd state_columns_;  ///< the values for the next on_sample
};

/// Writes rows as the simulator produces them (memory O(agents), whatever the number of
/// steps): time order, and at each time the agents in index order (an agent that stopped
/// early has no later rows). Columns as HomingCsvRecorder; text is buffered and handed to
/// the streams in large pieces; their state is checked by whoever commits them.
class HomingCsvStream : public HomingObserver {
 public:
  HomingCsvStream(std::ostream& trajectory, std::ostream& metrics, int dimension,
                  const std::vector<std::string>& state_columns = {});
  ~HomingCsvStream() override { flush(); }
  void on_sample(double t, int agent, const Eigen::VectorXd& position, const Eigen::VectorXd& estimate,
                 double V) override;
  void on_state_columns(double t, int agent, const Eigen::VectorXd& columns) override;
  void flush();

 private:
  std::ostream& trajectory_out_;
  std::ostream& metrics_out_;
  std::string trajectory_, metrics_;
  Eigen::VectorXd state_columns_;
};

/// trajectory.csv's header: t,agent,<coords>[,est_<coords>][,<state columns>].
std::string trajectory_header(int dimension, bool with_estimates,
                              const std::vector<std::string>& state_columns);

/// Bytes of trajectory.csv + metrics.csv a run would write (about 24 per number).
double estimated_csv_bytes(std::int64_t samples, std::int64_t rows_per_sample, int trajectory_columns,
                           int metrics_columns, std::int64_t metrics_rows_per_sample);

nlohmann::json to_json(const Eigen::VectorXd& v);
nlohmann::json to_json_points(const Eigen::MatrixXd& columns);
/// The integrator check's fields (`integrator`, `dt`, `integrator_stable`, `largest_stable_dt`,
/// null when every dt is stable) merged into `out`.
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
std::string integrator_warning(const IntegratorCheck& check, const SimulationOptions& options);
/// summary.json's `agent_model` (dynamics and the keys it reads); written only when the
/// model is not the default unsaturated single integrator, so default runs keep their bytes.
bool writes_agent_model(const AgentModel& model);
nlohmann::json agent_model_json(const AgentModel& model);
/// Dropouts and outliers: adds noise.dropout / noise.outliers to summary["noise"] and the
/// prediction's "scope" (the prediction is for the noise-free loop); nothing without them,
/// so such summaries keep their bytes.
void add_range_faults_json(nlohmann::json& summary, const NoiseModel& noise);
/// agents[].waypoints: any agent has a time-varying target; the prediction's wording for it.
bool has_waypoints(const std::vector<HomingAgent>& agents);
std::string waypoints_prediction_note();
nlohmann::json homing_summary(const Scenario& scenario, const PreparedHoming& prepared,
                              const HomingResult& result);

}  // namespace dcoupling::io
