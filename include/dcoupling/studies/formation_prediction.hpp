#pragma once
/// A formation scenario's prediction: the linearisation (analysis/formation_linearization.hpp)
/// at X_eq and at the equilibrium the scenario's start meets. Here, above sim/, because it
/// reads the scenario's start; the math below it knows no scenario.
#include <Eigen/Core>
#include <optional>

#include "dcoupling/analysis/formation_linearization.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/formation_simulation.hpp"
#include "dcoupling/sim/simulation_options.hpp"

namespace dcoupling {

/// R X_eq + r, the equilibrium the start X(0) (n x m) meets: R and r from its Kabsch fit to
/// the shape in force at t = 0 (the group's rotation is neutral, so a perturbed start keeps
/// the rotation it has), applied to the predicted (last) shape. nullopt when R is the
/// identity (to 1e-12): X_eq's own neighbourhood.
std::optional<Eigen::MatrixXd> formation_start_equilibrium(const FormationProblem& problem,
                                                           const FormationScenario& scenario,
                                                           const Eigen::MatrixXd& start);

/// What `check`, `run` and summary.json predict for the run from `start` (formation_start of
/// the scenario and its seed); nullopt when !linearization_affordable.
std::optional<FormationPrediction> predict_formation(const FormationProblem& problem,
                                                     const FormationScenario& scenario,
                                                     const SimulationOptions& options,
                                                     const Eigen::MatrixXd& start);

}  // namespace dcoupling
