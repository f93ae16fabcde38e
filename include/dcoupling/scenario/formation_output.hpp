#pragma once
/// Writers for `dcoupling run` on a formation scenario: trajectory.csv, metrics.csv (summary.json:
/// detail/summary_json.hpp) (the contract is docs/scenarios.md).
#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "dcoupling/scenario/scenario.hpp"
#include "dcoupling/sim/formation_simulation.hpp"
#include "dcoupling/studies/formation_prediction.hpp"

namespace dcoupling::scenario {

/// trajectory: t,agent,<coords>[,est_<coords>], one row per agent per sample, grouped by
/// agent as for homing (agent 0's rows first, each agent's in time order); the est_ columns
/// only for the distance-coupled law (the gradient law estimates nothing).
/// metrics: t,W, one row per sample.
class FormationCsvRecorder : public FormationObserver {
 public:
  FormationCsvRecorder(int dimension, bool with_estimates,
                       const std::vector<std::string>& state_columns = {});
  void on_sample(double t, const Eigen::MatrixXd& positions, const Eigen::MatrixXd* estimates,
                 double W) override;
  void on_state_columns(double, const Eigen::MatrixXd& columns) override { state_columns_ = columns; }
  std::string trajectory_csv() const;
  const std::string& metrics_csv() const { return metrics_; }

 private:
  bool with_estimates_;
  std::string trajectory_header_, metrics_;
  std::vector<std::string> agent_rows_;  ///< trajectory rows, one string per agent
  Eigen::MatrixXd state_columns_;        ///< the model's columns for the next on_sample
};

/// Streams the same rows as FormationCsvRecorder as they are produced, in time order
/// (at each time the agents in index order); memory O(agents) whatever the number of steps.
/// The rows are formatted straight into one buffer (std::to_chars, no string per number)
/// and handed to the stream in blocks of about 1 MiB.
class FormationCsvStream : public FormationObserver {
 public:
  FormationCsvStream(std::ostream& trajectory, std::ostream& metrics, int dimension, bool with_estimates,
                     const std::vector<std::string>& state_columns = {});
  ~FormationCsvStream() override { flush(); }
  void on_sample(double t, const Eigen::MatrixXd& positions, const Eigen::MatrixXd* estimates,
                 double W) override;
  void on_state_columns(double, const Eigen::MatrixXd& columns) override { state_columns_ = columns; }
  void flush();

 private:
  /// Room for `bytes` more at the end of the trajectory buffer (flushing or growing it).
  char* reserve_trajectory(std::size_t bytes);

  std::ostream& trajectory_out_;
  std::ostream& metrics_out_;
  bool with_estimates_;
  std::unique_ptr<char[]> trajectory_;  ///< not zero-filled: only [0, used_) is ever read
  std::size_t capacity_ = 0, used_ = 0;
  std::string metrics_;
  Eigen::MatrixXd state_columns_;
};

}  // namespace dcoupling::scenario
