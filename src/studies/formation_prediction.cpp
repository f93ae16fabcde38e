#include "dcoupling/studies/formation_prediction.hpp"

namespace dcoupling {

std::optional<Eigen::MatrixXd> formation_start_equilibrium(const FormationProblem& problem,
                                                           const FormationStart& start) {
  const int n = problem.dimension();
  if (start.positions.size() != 0 || start.rotation.size() == 0 ||
      start.rotation.isApprox(Eigen::MatrixXd::Identity(n, n), 1e-15))
    return std::nullopt;
  Eigen::MatrixXd equilibrium = start.rotation * problem.target();
  if (start.translation.size() > 0) equilibrium.colwise() += start.translation;
  return equilibrium;
}

std::optional<FormationPrediction> predict_formation(const FormationProblem& problem,
                                                     const FormationScenario& scenario,
                                                     const SimulationOptions& options) {
  if (!linearization_affordable(problem.controller)) return std::nullopt;
  return predict_formation(problem.controller, formation_start_equilibrium(problem, scenario.start),
                           options.integrator, options.dt, problem.model, problem.control);
}

}  // namespace dcoupling
