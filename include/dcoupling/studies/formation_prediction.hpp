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

/// R X_eq + r when the start is given by a rotation R that is not the identity (no explicit
/// positions): the equilibrium that start meets. nullopt: it meets X_eq's own neighbourhood.
std::optional<Eigen::MatrixXd> formation_start_equilibrium(const FormationProblem& problem,
                                                           const FormationStart& start);

/// What `check`, `run` and summary.json predict; nullopt when !linearization_affordable.
std::optional<FormationPrediction> predict_formation(const FormationProblem& problem,
                                                     const FormationScenario& scenario,
                                                     const SimulationOptions& options);

}  // namespace dcoupling
