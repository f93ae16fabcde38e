#pragma once
/// A homing experiment as plain data (what a scenario file says), and its preparation into
/// the simulator's model plus the linear prediction.
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "dcoupling/analysis/homing_prediction.hpp"
#include "dcoupling/estimation/pair_set.hpp"
#include "dcoupling/geometry/transform.hpp"
#include "dcoupling/sim/homing_simulation.hpp"
#include "dcoupling/sim/measurement.hpp"

namespace dcoupling {

struct HomingScenario {
  Eigen::MatrixXd believed_anchors;  ///< ã, n x p: where the controller believes they are
  AffineTransform world_T_anchor;    ///< a = T ã + r
  Eigen::MatrixXd gain;              ///< C, n x n
  PairSet pairs;
  Eigen::MatrixXd starts;   ///< n x agents
  Eigen::MatrixXd targets;  ///< n x agents, x_eq in the anchor frame
  NoiseModel noise;
  AgentModel model;          ///< the agents' body (default: the paper's single integrator)
  Eigen::VectorXd headings;  ///< unicycle: θ(0) per agent, radians (empty: all 0)
  SampledControl control;    ///< control.period / control.delay (default: continuous)
  /// agents[].waypoints: per agent (empty for a fixed target), t and target read, the
  /// equilibria filled by prepare_homing; targets.col(k) is then the last waypoint's target.
  std::vector<std::vector<HomingWaypoint>> waypoints;
  /// `safety:` (sim/safety.hpp); with margin_auto, prepare_homing fills filter.margin (§8.3).
  std::optional<SafetySettings> safety;

  int dimension() const { return static_cast<int>(believed_anchors.rows()); }
};

struct PreparedHoming {
  HomingProblem problem;
  std::vector<HomingAgent> agents;  ///< with predicted equilibria
  HomingPrediction prediction;
};

/// Builds the estimator (throws std::invalid_argument for degenerate anchors), the true
/// anchors, and each agent's predicted equilibrium.
PreparedHoming prepare_homing(const HomingScenario& scenario);

}  // namespace dcoupling
