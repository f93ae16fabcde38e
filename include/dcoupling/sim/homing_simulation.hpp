#pragma once
/// Homing agents under the distance-coupled controller; the body (single integrator x' = u,
/// double integrator, unicycle) is the problem's AgentModel.
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "dcoupling/control/agent_model.hpp"
#include "dcoupling/control/homing_controller.hpp"
#include "dcoupling/control/sampled_control.hpp"
#include "dcoupling/estimation/distance_coupled_estimator.hpp"
#include "dcoupling/estimation/range_subset_estimator.hpp"
#include "dcoupling/sim/measurement.hpp"
#include "dcoupling/sim/safety.hpp"
#include "dcoupling/sim/simulation_options.hpp"

namespace dcoupling {

/// The constant description of a homing run (the "model").
struct HomingProblem {
  DistanceCoupledEstimator estimator;  ///< built on the anchors the controller believes (ã)
  Eigen::MatrixXd true_anchors;        ///< where the anchors are (a = T ã + r), n x p
  HomingController controller;
  NoiseModel noise;
  AgentModel model;          ///< the agents' body; positions are its ranging point
  SampledControl control{};  ///< sampled-data control with delay (default: continuous)
  /// Dropouts: the RangeSubsetEstimator of `estimator`, built once by prepare_subset_estimator
  /// (which prepare_homing calls). Empty: simulate_homing builds it per call. Call it again
  /// after changing estimator or noise.
  std::optional<RangeSubsetEstimator> subsets{};
  void prepare_subset_estimator();
  /// `safety:` (sim/safety.hpp): each agent's command filtered against the others' broadcast
  /// estimates (late by control.delay samples, a broadcast lost with the noise's dropout
  /// probability) and its measured ranges to them; the command is then held over each step.
  std::optional<SafetySettings> safety{};
};

/// A target in force from time t (agents[].waypoints), with its predicted equilibrium.
struct HomingWaypoint {
  double t = 0.0;
  Eigen::VectorXd target;       ///< x_eq in the anchor frame
  Eigen::VectorXd equilibrium;  ///< predicted x* for this target
};

struct HomingAgent {
  Eigen::VectorXd start;
  Eigen::VectorXd target;       ///< x_eq in the anchor frame (with waypoints: the last one's)
  Eigen::VectorXd equilibrium;  ///< predicted x*: V = |x - x*|^2 (with waypoints: the last one's)
  double heading = 0.0;         ///< unicycle: θ(0), radians
  /// Time-varying target: waypoints[0].t = 0, times strictly increasing; the one in force at
  /// t is the last with t_k <= t (switch_step, sim/schedule.hpp). Empty: `target` throughout.
  std::vector<HomingWaypoint> waypoints{};
};

struct HomingAgentResult {
  Eigen::VectorXd final_position;
  double final_V = 0.0;
  RunStatus status = RunStatus::max_time;
  std::int64_t steps = 0;
  double time = 0.0;
  int waypoint = 0;  ///< the waypoint in force at the end (final_V is measured to it); 0 without
};

struct HomingResult {
  RunStatus status = RunStatus::converged;  ///< worst over agents
  std::int64_t steps = 0;                   ///< steps of the longest-running agent
  double time = 0.0;
  std::vector<HomingAgentResult> agents;
  std::optional<SafetyResult> safety{};  ///< with problem.safety
};

/// Receives recorded samples; on_sample must not throw.
class HomingObserver {
 public:
  virtual ~HomingObserver() = default;
  /// position and estimate are the state at t and the estimate the controller used there.
  virtual void on_sample(double t, int agent, const Eigen::VectorXd& position,
                         const Eigen::VectorXd& estimate, double V) = 0;
  /// Called just before on_sample for the same sample when the model has state columns
  /// (AgentModel::state_column_names: velocity, heading); must not throw.
  virtual void on_state_columns(double /*t*/, int /*agent*/, const Eigen::VectorXd& /*columns*/) {}
  /// With safety: the minimum pairwise distance of the true positions at t, once per recorded
  /// step, before that step's samples; must not throw.
  virtual void on_min_distance(double /*t*/, double /*distance*/) {}
};

/// Stands in for the estimator and the controller inside simulate_homing's loop: the
/// simulator measures the ranges (noise, outliers, dropouts as NaN) and hands them over, the
/// link returns the estimate and the command (`dcoupling plant`: the controller is another
/// process, runtime/plant.hpp). Called wherever the simulator would estimate: at every
/// integrator evaluation (continuous) or at each sample (control.period), `t` the step's
/// start time; and once per finished agent for its final row (`command` null).
class HomingControlLink {
 public:
  virtual ~HomingControlLink() = default;
  virtual void exchange(double t, int agent, const Eigen::VectorXd& ranges, Eigen::VectorXd& estimate,
                        Eigen::VectorXd* command) = 0;
};

/// Runs every agent in lockstep until each converged, diverged, or the duration ran out.
/// An agent converges when V (plus |v|^2 for a double integrator: it must also stop; plus
/// |u|^2 of the held and queued commands with control.period, judged at sample instants only,
/// so an agent passing through x* mid-period is not stopped) falls
/// below converged_below, V measured to the equilibrium of the waypoint in force (an agent
/// converges only once its last waypoint is in force); it diverges when its ranging point leaves the
/// diverged_above ball. Agent k's noise comes from Rng(seed, {k}) alone. Throws std::invalid_argument on
/// inconsistent sizes or invalid options.
HomingResult simulate_homing(const HomingProblem& problem, const std::vector<HomingAgent>& agents,
                             const SimulationOptions& options, std::uint64_t seed,
                             HomingObserver* observer = nullptr, HomingControlLink* link = nullptr);

}  // namespace dcoupling
