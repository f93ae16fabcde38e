#pragma once
/// Writers for `dcoupling run` on a homing scenario: trajectory.csv, metrics.csv (summary.json:
/// detail/summary_json.hpp).
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "dcoupling/scenario/scenario.hpp"
#include "dcoupling/sim/homing_scenario.hpp"

namespace dcoupling::scenario {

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

}  // namespace dcoupling::scenario
