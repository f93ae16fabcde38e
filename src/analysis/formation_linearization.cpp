#include "dcoupling/analysis/formation_linearization.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <variant>

namespace dcoupling {
namespace {
const Eigen::MatrixXd& law_target(const FormationLawVariant& law) {
  return std::visit([](const auto& l) -> const Eigen::MatrixXd& { return l.target(); }, law);
}
}  // namespace

bool linearization_affordable(const FormationLawVariant& law) {
  const Eigen::MatrixXd& target = law_target(law);
  return linearization_affordable(static_cast<int>(target.rows()), static_cast<int>(target.cols()));
}

std::optional<FrameworkRigidity> framework_rigidity(const GradientFormation& law) {
  if (!linearization_affordable(static_cast<int>(law.target().rows()), static_cast<int>(law.target().cols())))
    return std::nullopt;
  return FrameworkRigidity{law.rigidity_rank(), law.rigid_rank()};
}

FormationLinearization linearize_formation(const FormationLawVariant& law, const AgentModel& model) {
  return linearize_formation(law, law_target(law), model);
}

FormationLinearization linearize_formation(const FormationLawVariant& law, const Eigen::MatrixXd& at,
                                           const AgentModel& model) {
  const Eigen::MatrixXd& target = law_target(law);
  if (at.rows() != target.rows() || at.cols() != target.cols())
    throw std::invalid_argument("linearisation point: expected " + std::to_string(target.cols()) +
                                " agents of " + std::to_string(target.rows()) + " coordinates, got " +
                                std::to_string(at.cols()) + "x" + std::to_string(at.rows()));
  FormationLinearization out;
  out.jacobian = std::visit([&at](const auto& l) { return l.jacobian(at); }, law);
  const int n = static_cast<int>(target.rows());
  out.rigid_modes = n * (n + 1) / 2;
  // Double integrator: each rigid motion stays one zero eigenvalue (velocity 0) when D is invertible.
  out.closed_loop_matrix = model.closed_loop_matrix(out.jacobian, n);
  out.stability = classify_stability(out.closed_loop_matrix, out.rigid_modes);
  out.eigenvalues = out.stability.eigenvalues;
  out.verdict = out.stability.verdict;
  out.largest_transverse_real_part = out.stability.largest_real_part;
  out.locally_stable = out.verdict == Verdict::stable;
  out.marginal = out.verdict == Verdict::marginal;
  return out;
}

std::optional<FormationPrediction> predict_formation(const FormationLawVariant& law,
                                                     const std::optional<Eigen::MatrixXd>& start_equilibrium,
                                                     Integrator integrator, double dt,
                                                     const AgentModel& model, const SampledControl& control) {
  if (!linearization_affordable(law)) return std::nullopt;
  const Eigen::MatrixXd& target = law_target(law);
  FormationPrediction out;
  out.at_target = linearize_formation(law, target, model);
  out.start_equilibrium = target;
  if (start_equilibrium) {
    out.start_equilibrium = *start_equilibrium;
    out.at_start = linearize_formation(law, out.start_equilibrium, model);
  }
  out.integrator = check_integrator(out.deciding().stability, integrator, dt);
  if (control.sampled())
    out.sampled = SampledLoop(out.deciding().jacobian, model, static_cast<int>(target.rows()),
                              out.deciding().rigid_modes)
                      .predict(control);
  return out;
}

}  // namespace dcoupling
