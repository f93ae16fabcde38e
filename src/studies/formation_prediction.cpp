#include "dcoupling/studies/formation_prediction.hpp"

#include "dcoupling/geometry/kabsch.hpp"

namespace dcoupling {

std::optional<Eigen::MatrixXd> formation_start_equilibrium(const FormationProblem& problem,
                                                           const FormationScenario& scenario,
                                                           const Eigen::MatrixXd& start) {
  const int n = problem.dimension();
  const Eigen::MatrixXd& initial = scenario.initial_formation();
  if (start.rows() != initial.rows() || start.cols() != initial.cols() || !start.allFinite())
    return std::nullopt;
  // Ψ X(0) + ψ ≈ X_eq, so X(0) ≈ R X_eq + r with R = Ψᵀ, r = -Ψᵀ ψ.
  const RigidAlignment fit = kabsch(start, initial);
  if (fit.rotation.isApprox(Eigen::MatrixXd::Identity(n, n), 1e-12)) return std::nullopt;
  const Eigen::MatrixXd R = fit.rotation.transpose();
  Eigen::MatrixXd equilibrium = R * problem.target();
  equilibrium.colwise() -= R * fit.translation;
  return equilibrium;
}

std::optional<FormationPrediction> predict_formation(const FormationProblem& problem,
                                                     const FormationScenario& scenario,
                                                     const SimulationOptions& options,
                                                     const Eigen::MatrixXd& start) {
  if (!linearization_affordable(problem.controller)) return std::nullopt;
  return predict_formation(problem.controller, formation_start_equilibrium(problem, scenario, start),
                           options.integrator, options.dt, problem.model, problem.control);
}

}  // namespace dcoupling
