#pragma once
/// A formation experiment as plain data (what a scenario file says), its initial condition
/// and its preparation into the simulator's model.
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include "dcoupling/control/formation_laws.hpp"
#include "dcoupling/sim/formation_simulation.hpp"
#include "dcoupling/sim/measurement.hpp"

namespace dcoupling {

/// X(0) = R (X_eq + ω) + r, ω_ik ~ U[-eps, eps], drawn from Rng(seed, {kFormationStartStream}).
inline constexpr std::uint64_t kFormationStartStream = 1;

struct FormationStart {
  Eigen::MatrixXd positions;    ///< explicit X(0), n x m; when empty X(0) is generated
  double perturbation = 0.0;    ///< eps
  Eigen::MatrixXd rotation;     ///< R, n x n, about the origin (identity when empty)
  Eigen::VectorXd translation;  ///< r (zeros when empty)
  Eigen::VectorXd headings;     ///< unicycle: θ_k(0), radians, m entries (empty: all 0)
};

/// One entry of formation_schedule: X_eq in force from t.
struct FormationShape {
  double t = 0.0;
  Eigen::MatrixXd formation;  ///< n x m
};

struct FormationScenario {
  Eigen::MatrixXd formation;  ///< X_eq, n x m, one agent per column (with a schedule: the last shape)
  /// The law and its parameters (control/formation_laws.hpp), built on each shape by prepare_formation.
  FormationLawParameters law = DistanceCoupledParameters{};
  FormationStart start;
  NoiseModel noise;
  AgentModel model;        ///< the agents' body (default: the paper's single integrator)
  SampledControl control;  ///< control.period / control.delay (default: continuous)
  /// formation_schedule (empty: `formation` throughout); schedule[0].t = 0, the start is
  /// generated around schedule[0].formation, the prediction is for the last shape.
  std::vector<FormationShape> schedule;
  /// `safety:` (sim/safety.hpp); with margin_auto, prepare_formation fills filter.margin (§8.3).
  std::optional<SafetySettings> safety;

  /// The shape in force at t = 0 (what a generated start perturbs).
  const Eigen::MatrixXd& initial_formation() const {
    return schedule.empty() ? formation : schedule.front().formation;
  }
  int dimension() const { return static_cast<int>(formation.rows()); }
  int agent_count() const { return static_cast<int>(formation.cols()); }
};

/// X(0): the explicit positions, or R (X_eq + ω) + r with ω drawn coordinate by coordinate,
/// agent 0 first (column order). Both laws get the same X(0) from the same seed.
Eigen::MatrixXd formation_start(const FormationScenario& scenario, std::uint64_t seed);

/// Builds the controller of the chosen law. Throws std::invalid_argument whose message
/// starts with the offending key (formation, gain, pairs, edges, start).
FormationProblem prepare_formation(const FormationScenario& scenario);

}  // namespace dcoupling
