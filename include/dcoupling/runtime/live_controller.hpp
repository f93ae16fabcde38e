#pragma once
/// The controller of `dcoupling live` as a step API: one completed epoch of one agent's ranges
/// in, its estimate and command out. It is the simulator's estimator and controller, not a
/// copy: the estimate from the ranges that arrived (RangeSubsetEstimator, which with every
/// range present is the full DistanceCoupledEstimator's, eq:distance-coupled_position), or
/// the tracking filter's (RangeTracker, `--track`); the command u = C (x̃ - x_eq)
/// (eq:distance-coupled_control, HomingController) to the target in force.
///
/// Targets in force: an agent's waypoints switch on the simulation's step grid as in
/// `dcoupling run` (sim/schedule.hpp): the epoch at time t lies in step floor(t / dt + 1e-9),
/// and the waypoint in force over step k is the last whose switch_step is <= k.
///
/// Too few ranges for a fix (or a track not yet started): status held, the last estimate is
/// kept (the target until a first fix), so the command is the last one unless a waypoint
/// switched, as the simulator holds it under dropouts. step() never allocates.
///
/// Formation scenarios (the distance-coupled law, eq:formation_control): agent k's "anchors"
/// are the other agents, its ranges the inter-agent ones (entry k, its own, is not a range),
/// its estimate x̃_k the law's estimator on them (the subset one under dropouts) and its
/// command u_k = C (x̃_k - x_eq,k); a formation_schedule switches shapes on the step grid as
/// waypoints do. Refused: the gradient law (its u_k sums (d_kj^2 - d*_kj^2) (x_j - x_k), the
/// directions to the others, which ranges do not carry) and --track (the tracker fits a moving
/// tag to fixed anchors; a formation's anchors are the other agents, which move, and the law's
/// convergence rests on the affine x̃_k = W d_k^2 + c it is given).
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "dcoupling/estimation/range_subset_estimator.hpp"
#include "dcoupling/localization/range_tracker.hpp"
#include "dcoupling/sim/formation_simulation.hpp"
#include "dcoupling/sim/homing_scenario.hpp"

namespace dcoupling::runtime {

/// What a command line says about itself: `ok` (from this epoch's ranges), `held` (too few
/// ranges: the last estimate held), `stale` (no ranges for the watchdog's time: zero command),
/// `stopped` (the controller was stopped: zero command).
enum class CommandStatus { ok, held, stale, stopped };
const char* to_string(CommandStatus status);

/// One agent's command.
struct LiveCommand {
  double t = 0.0;
  int agent = 0;
  Eigen::VectorXd estimate;  ///< n, anchor frame
  Eigen::VectorXd command;   ///< n
  CommandStatus status = CommandStatus::ok;
  int ranges = 0;  ///< ranges of the epoch
  /// n x n position covariance from the tracker (--track, once started); else empty rows.
  Eigen::MatrixXd covariance;
  bool has_covariance = false;
};

struct LiveOptions {
  bool track = false;                 ///< the tracking filter instead of single-epoch estimates
  TrackerOptions tracker{};           ///< with track (range_sigma: from the scenario's noise when unset)
  std::optional<double> range_sigma;  ///< with track; default: the scenario's noise (uniform eps/sqrt 3)
  double dt = 0.01;                   ///< the scenario's simulation.dt: the step grid of waypoint switches
};

class LiveController {
 public:
  /// Throws InvalidInput for options the tracker refuses (or a dt <= 0).
  LiveController(const PreparedHoming& prepared, LiveOptions options = {});
  /// A formation under the distance-coupled law. Throws InvalidInput (field controller.law)
  /// for the gradient law, (field --track) with track.
  LiveController(const FormationProblem& formation, LiveOptions options = {});

  int dimension() const { return n_; }
  int anchor_count() const { return p_; }
  int agent_count() const { return static_cast<int>(agents_.size()); }
  const LiveOptions& options() const { return options_; }
  /// The scenario's sampled-data settings (control.period, control.delay).
  const SampledControl& control() const { return *control_; }
  bool formation() const { return formation_ != nullptr; }
  /// Ranges that complete an epoch: every anchor's (homing), every other agent's (formation).
  int ranges_per_epoch() const { return formation_ ? p_ - 1 : p_; }

  /// Agent `agent`'s completed epoch at time t: ranges[i] to anchor i (anchor_count entries),
  /// NaN where none arrived. Returns its command (valid until the next call for this agent).
  /// Never allocates.
  const LiveCommand& step(int agent, double t, std::span<const double> ranges);
  /// A zero command with the agent's last estimate (status stale or stopped). Never allocates.
  const LiveCommand& zero(int agent, double t, CommandStatus status);
  /// u = C (x̃ - x_eq) from the agent's last estimate to the target in force at t (the
  /// sampled loop's command at a sample). Never allocates.
  void command_at(int agent, double t, Eigen::Ref<Eigen::VectorXd> command_out) const;
  /// The target in force at t for `agent` (waypoints on the step grid).
  const Eigen::VectorXd& target_at(int agent, double t) const;
  /// The agent's last command (its status as issued).
  const LiveCommand& last(int agent) const { return agents_[static_cast<std::size_t>(agent)].out; }

 private:
  struct Agent {
    const HomingAgent* spec = nullptr;
    std::vector<std::int64_t> switch_steps;
    LiveCommand out;
    RangeSubsetWorkspace subset{1, 1};
    TrackState track;
    std::vector<RangeMeasurement> measurements;
    bool has_estimate = false;
  };

  // One estimator and controller per shape in force (homing: one).
  struct Shape {
    std::int64_t from_step = 0;
    RangeSubsetEstimator estimator;
    HomingController controller;
    std::vector<Eigen::VectorXd> targets;  ///< formation: x_eq,k per agent
    const DistanceCoupledFormation* law = nullptr;  ///< formation: its command, the simulator's bits
  };
  int shape_at(double t) const;
  std::int64_t step_of(double t) const;
  void init_agents(int count);
  void command_of(const Shape& shape, int agent, double t, const Eigen::VectorXd& estimate,
                  Eigen::Ref<Eigen::VectorXd> command_out) const;

  const PreparedHoming* homing_ = nullptr;
  const FormationProblem* formation_ = nullptr;
  const SampledControl* control_ = nullptr;
  LiveOptions options_;
  int n_ = 0, p_ = 0;
  std::vector<Shape> shapes_;
  std::optional<RangeTracker> tracker_;
  std::vector<Agent> agents_;
  // Formation: every agent's last estimate and the law's U = C (X̃ - X_eq) of them (n x m),
  // so that u_k is the column the simulator computes, bit for bit.
  mutable Eigen::MatrixXd estimates_, commands_;
};

}  // namespace dcoupling::runtime
