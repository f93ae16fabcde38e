#include "dcoupling/analysis/formation_linearization.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <variant>

#include <Eigen/Eigenvalues>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/geometry/kabsch.hpp"
#include "dcoupling/geometry/transform.hpp"

namespace dcoupling {

bool linearization_affordable(const FormationLawVariant& law) {
  if (std::holds_alternative<DistanceCoupledFormation>(law)) return true;
  const Eigen::MatrixXd& target = law_target(law);
  return linearization_affordable(static_cast<int>(target.rows()), static_cast<int>(target.cols()));
}

std::string linearization_skipped_reason(const FormationLawVariant& law) {
  const Eigen::MatrixXd& target = law_target(law);
  return "not computed: the " + std::string(law_name(law)) +
         " law is linearised for n m <= " + value_text(kMaxLinearizedCoordinates) +
         " coordinates (a dense eigenvalue problem), this group has " +
         value_text(target.rows() * target.cols());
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
    throw InvalidInput("reduced linearisation",
                       value_text(law.agent_count()) + " agents of " + value_text(law.dimension()) +
                           " coordinates (more than n + 1)",
                       value_text(at.cols()) + "x" + value_text(at.rows()));
  FormationLinearization out;
  out.dimension = static_cast<int>(n);
  out.rigid_modes = static_cast<int>(n * (n + 1) / 2);
  reduce_distance_coupled(law, at, out);
  // Double integrator: [[0, I], [J_b, -I ⊗ D]] per block; ‖.‖_F² adds n m and m ‖D‖_F².
  std::vector<SpectralBlock> closed;
  for (const SpectralBlock& b : out.blocks)
    closed.push_back(
        {model.closed_loop_matrix(b.matrix, static_cast<int>(n)), b.multiplicity, b.invariant_zero_modes});
  out.stability = classify_blocks(closed, model.closed_loop_norm(out.jacobian_norm, at.size(), at.cols()));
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
    throw InvalidInput("linearisation point",
                       value_text(target.cols()) + " agents of " + value_text(target.rows()) + " coordinates",
                       value_text(at.cols()) + "x" + value_text(at.rows()));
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

double StableRotationBand::margin_deg(double theta_deg) const {
  if (full_circle) return std::numeric_limits<double>::infinity();
  // θ taken to the turn nearest the band's middle, so a band across 180° compares alike.
  const double middle = 0.5 * (lower_deg + upper_deg);
  const double theta = middle + std::remainder(theta_deg - middle, 360.0);
  return std::min(theta - lower_deg, upper_deg - theta);
}

namespace {
// The loop at R(θ) X_eq as the prediction judges it (sampled when control is): stable or not,
// and a margin that is < 0 inside and crosses 0 at an end (largest transverse real part; the
// sampled loop's spectral radius - 1), for the step and the refinement.
struct RotatedLoop {
  bool stable = false;
  double margin = 0.0;
};
RotatedLoop loop_at_rotation(const FormationLawVariant& law, const AgentModel& model,
                             const SampledControl& control, double theta_deg) {
  const FormationLinearization l = linearize_formation(law, rotation_2d(theta_deg) * law_target(law), model);
  if (!control.sampled()) return {l.verdict == Verdict::stable, l.largest_transverse_real_part};
  const SampledLoopPrediction p =
      SampledLoop(l.jacobian, model, 2, l.rigid_modes).evaluate(control.period, control.delay);
  return {p.verdict == Verdict::stable, p.spectral_radius - 1.0};
}

// One end of the band from `origin` (where the loop is `from`, stable) in direction `sign`, or
// none within `limit` (a turn away): steps of |margin| / speed degrees (bounded to [0.05°, 10°])
// until a rotation is unstable, then regula falsi on the margin to 1e-9°.
template <class LoopAt>
std::optional<double> band_end(const LoopAt& at, const RotatedLoop& from, double origin, double speed,
                               double sign, double limit) {
  constexpr double kDegree = std::numbers::pi / 180.0;
  constexpr double kSmallestStep = 0.05, kLargestStep = 10.0, kResolution = 1e-9;  // degrees
  double inside = origin, outside = origin;
  RotatedLoop in = from, out;
  for (;;) {
    const double step = std::clamp(std::abs(in.margin) / speed / kDegree, kSmallestStep, kLargestStep);
    const double theta = inside + sign * step;
    if (sign * (theta - limit) >= 0.0) return std::nullopt;
    out = at(theta);
    if (!out.stable) {
      outside = theta;
      break;
    }
    inside = theta;
    in = out;
  }
  // Regula falsi on the margin (Illinois: the side kept twice running has its margin halved;
  // every 8th point a bisection), each point sorted by its verdict, to kResolution.
  double f_in = in.margin, f_out = out.margin;
  int last_side = 0;  // +1: the last point was stable, -1: not
  for (int iteration = 0; iteration < 200 && std::abs(outside - inside) > kResolution; ++iteration) {
    double theta = 0.5 * (inside + outside);
    if (f_in < 0.0 && f_out > 0.0 && iteration % 8 != 7) {
      const double falsi = inside + (outside - inside) * (f_in / (f_in - f_out));
      const double guard = 0.01 * kResolution;
      if (std::abs(falsi - inside) > guard && std::abs(falsi - outside) > guard) theta = falsi;
    }
    const RotatedLoop probe = at(theta);
    if (probe.stable) {
      inside = theta;
      f_in = probe.margin;
      if (last_side == 1) f_out *= 0.5;
      last_side = 1;
    } else {
      outside = theta;
      f_out = probe.margin;
      if (last_side == -1) f_in *= 0.5;
      last_side = -1;
    }
  }
  return inside;
}
}  // namespace

StableRotationBand stable_rotation_band(const FormationLawVariant& law, const AgentModel& model,
                                        const SampledControl& control, double seed_deg) {
  StableRotationBand band;
  band.grown_from_deg = seed_deg;
  const Eigen::MatrixXd& target = law_target(law);
  const int n = static_cast<int>(target.rows()), m = static_cast<int>(target.cols());
  if (n != 2) {
    band.note = "a rotation in " + value_text(n) + "-D is not one angle (2-D only)";
    return band;
  }
  const int loop_size = model.state_size(n) * m;
  if (!linearization_affordable(law) || loop_size > kMaxRotationBandLoopSize) {
    band.note = "the loop has " + value_text(loop_size) + " coordinates (> " +
                value_text(kMaxRotationBandLoopSize) +
                "): each rotation is one O((n m)^3) linearisation, about 60 of them; not computed";
    return band;
  }
  // The gradient law: U(R X) = R U(X), so J at R X_eq is (I ⊗ R) J (I ⊗ Rᵀ), the same spectrum.
  const bool equivariant = std::holds_alternative<GradientFormation>(law);
  auto at = [&](double theta) { return loop_at_rotation(law, model, control, equivariant ? 0.0 : theta); };
  RotatedLoop from = at(seed_deg);
  if (!from.stable) {
    band.grown_from_deg = 0.0;
    if (seed_deg == 0.0 || !(from = at(0.0)).stable) {
      band.note = "the loop is not stable at the start's rotation nor at X_eq itself";
      return band;
    }
  }
  band.computed = true;
  if (equivariant) {
    band.full_circle = true;
    band.lower_deg = -180.0;
    band.upper_deg = 180.0;
    return band;
  }
  // Steps of |margin| / speed: an eigenvalue of J (I ⊗ R(θ)ᵀ) moves about ρ(J) per radian
  // (exactly, with C = α I: μ e^{iθ}; the sampled loop's by about T ρ(J) (d + 1)); bounded to
  // [0.05°, 10°].
  const Eigen::MatrixXd J = std::visit([&target](const auto& l) { return l.jacobian(target); }, law);
  double speed =
      std::max(1e-300, Eigen::EigenSolver<Eigen::MatrixXd>(J, false).eigenvalues().cwiseAbs().maxCoeff());
  if (control.sampled()) speed *= control.period * (control.delay + 1);
  const double origin = band.grown_from_deg;
  const auto end_towards = [&](double sign, double limit) {
    return band_end(at, from, origin, speed, sign, limit);
  };
  const auto upper = end_towards(+1.0, origin + 360.0);
  if (!upper) {
    band.full_circle = true;
    band.lower_deg = -180.0;
    band.upper_deg = 180.0;
    return band;
  }
  band.upper_deg = *upper;
  // θ just above upper is unstable, so is the same θ a turn lower: the band ends there at the latest.
  band.lower_deg = end_towards(-1.0, *upper - 360.0).value_or(*upper - 360.0);
  return band;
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
  if (target.rows() == 2) {
    // The start's rotation: R of R X_eq + r (the Kabsch fit of X_eq onto it is Rᵀ).
    const Eigen::MatrixXd R = kabsch(out.start_equilibrium, target).rotation.transpose();
    out.start_rotation_deg = std::atan2(R(1, 0), R(0, 0)) * (180.0 / std::numbers::pi) + 0.0;  // no -0
  }
  out.rotation_band = stable_rotation_band(law, model, control, out.start_rotation_deg.value_or(0.0));
  out.integrator = check_integrator(out.deciding().stability, integrator, dt);
  if (control.sampled()) out.sampled = sampled_loop(out.deciding(), model).predict(control);
  return out;
}

}  // namespace dcoupling
