#include "dcoupling/analysis/formation_linearization.hpp"

#include <Eigen/Cholesky>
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
  if (std::holds_alternative<DistanceCoupledFormation>(law)) return true;
  const Eigen::MatrixXd& target = law_target(law);
  return linearization_affordable(static_cast<int>(target.rows()), static_cast<int>(target.cols()));
}

std::string linearization_skipped_reason(const FormationLawVariant& law) {
  const Eigen::MatrixXd& target = law_target(law);
  return "not computed: the " + std::string(law_name(law)) +
         " law is linearised for n m <= " + std::to_string(kMaxLinearizedCoordinates) +
         " coordinates (a dense eigenvalue problem), this group has " +
         std::to_string(target.rows() * target.cols());
}

namespace {

// The distance-coupled Jacobian's diagonal blocks (FormationLinearization::reduced). The
// affine fields v_k = Σ_b c_b φ_b(y_k), φ_b(y) = y_b / s (b < n) and φ_n = 1, are a basis of
// n + 1 virtual agents (coordinate b n + a: output a of φ_b), so a damping D acts on them as
// I ⊗ D as on real agents. J maps an affine field to an affine field (the product's
// M v_k + G y_k + g), so the least-squares fit of J's image in that basis is exact.
void reduce_distance_coupled(const DistanceCoupledFormation& law, const Eigen::MatrixXd& at,
                             FormationLinearization& out) {
  const auto factors = law.jacobian_factors(at);
  const Eigen::Index n = at.rows(), m = at.cols();
  const double s = std::max(1e-300, factors.centred.cwiseAbs().maxCoeff());
  Eigen::MatrixXd phi(n + 1, m);
  phi.topRows(n) = factors.centred / s;
  phi.row(n).setOnes();
  const Eigen::LDLT<Eigen::MatrixXd> gram(phi * phi.transpose());
  const Eigen::Index affine = n * (n + 1);
  Eigen::MatrixXd block(affine, affine);
  for (Eigen::Index b = 0; b <= n; ++b)
    for (Eigen::Index a = 0; a < n; ++a) {
      Eigen::MatrixXd field = Eigen::MatrixXd::Zero(n, m);
      field.row(a) = phi.row(b);
      const Eigen::MatrixXd image = factors.apply(field);
      const Eigen::MatrixXd coefficients = gram.solve(phi * image.transpose()).transpose();  // n x (n + 1)
      block.col(b * n + a) = Eigen::Map<const Eigen::VectorXd>(coefficients.data(), affine);
    }
  out.reduced = true;
  out.jacobian_norm = factors.frobenius_norm();
  out.blocks = {SpectralBlock{block, 1, out.rigid_modes},
                SpectralBlock{factors.loop, static_cast<int>(m - n - 1), 0}};
}

}  // namespace

std::optional<FrameworkRigidity> framework_rigidity(const GradientFormation& law) {
  if (!linearization_affordable(static_cast<int>(law.target().rows()), static_cast<int>(law.target().cols())))
    return std::nullopt;
  return FrameworkRigidity{law.rigidity_rank(), law.rigid_rank()};
}

SampledLoop sampled_loop(const FormationLinearization& lin, const AgentModel& model) {
  const int n = lin.dimension;
  if (lin.reduced) return SampledLoop(lin.blocks, lin.jacobian_norm, model, n);
  return SampledLoop(lin.jacobian, model, n, lin.rigid_modes);
}

FormationLinearization linearize_reduced(const DistanceCoupledFormation& law, const Eigen::MatrixXd& at,
                                         const AgentModel& model) {
  const Eigen::Index n = at.rows();
  if (at.rows() != law.dimension() || at.cols() != law.agent_count() || at.cols() <= n + 1)
    throw std::invalid_argument("reduced linearisation: expected " + std::to_string(law.agent_count()) +
                                " agents of " + std::to_string(law.dimension()) +
                                " coordinates (more than n + 1), got " + std::to_string(at.cols()) + "x" +
                                std::to_string(at.rows()));
  FormationLinearization out;
  out.dimension = static_cast<int>(n);
  out.rigid_modes = static_cast<int>(n * (n + 1) / 2);
  reduce_distance_coupled(law, at, out);
  // Double integrator: [[0, I], [J_b, -I ⊗ D]] per block; ‖.‖_F² adds n m and m ‖D‖_F².
  std::vector<SpectralBlock> closed;
  for (const SpectralBlock& b : out.blocks)
    closed.push_back(
        {model.closed_loop_matrix(b.matrix, static_cast<int>(n)), b.multiplicity, b.invariant_zero_modes});
  double norm = out.jacobian_norm;
  if (model.dynamics == AgentDynamics::double_integrator)
    norm = std::sqrt(norm * norm + static_cast<double>(at.size()) +
                     static_cast<double>(at.cols()) * model.damping.squaredNorm());
  out.stability = classify_blocks(closed, norm);
  out.eigenvalue_count = out.stability.eigenvalues.size();
  for (std::size_t i = 0; i < out.stability.eigenvalues.size() && out.eigenvalues.size() < kListedEigenvalues;
       ++i)
    if (!std::binary_search(out.stability.set_aside.begin(), out.stability.set_aside.end(), i))
      out.eigenvalues.push_back(out.stability.eigenvalues[i]);
  out.verdict = out.stability.verdict;
  out.largest_transverse_real_part = out.stability.largest_real_part;
  out.locally_stable = out.verdict == Verdict::stable;
  out.marginal = out.verdict == Verdict::marginal;
  return out;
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
  const int n = static_cast<int>(target.rows());
  out.dimension = n;
  out.rigid_modes = n * (n + 1) / 2;
  const auto* dc = std::get_if<DistanceCoupledFormation>(&law);
  if (dc && !linearization_affordable(n, static_cast<int>(target.cols())))
    return linearize_reduced(*dc, at, model);
  {
    out.jacobian = std::visit([&at](const auto& l) { return l.jacobian(at); }, law);
    out.jacobian_norm = out.jacobian.norm();
    // Double integrator: each rigid motion stays one zero eigenvalue (velocity 0) when D is invertible.
    out.closed_loop_matrix = model.closed_loop_matrix(out.jacobian, n);
    out.stability = classify_stability(out.closed_loop_matrix, out.rigid_modes);
    out.eigenvalues = out.stability.eigenvalues;
    out.eigenvalue_count = out.eigenvalues.size();
  }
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
  if (control.sampled()) out.sampled = sampled_loop(out.deciding(), model).predict(control);
  return out;
}

}  // namespace dcoupling
