#pragma once
/// The one stability classifier every prediction uses (homing C Tᵀ, the formation
/// linearisation, the sweep column), and the integrator check on the same eigenvalues.
///
/// Rounding moves a simple (or repeated but non-defective) eigenvalue by about eps ‖J‖, but
/// splits a k x k Jordan block by about (eps ‖J‖)^(1/k) ‖J‖^(1-1/k): a defective eigenvalue
/// on the imaginary axis comes out as a pair ±sqrt(eps) ‖J‖ off it. So a real part within
/// 1e-9 max(1, ‖J‖_F) of 0 is on the axis (`marginal`); the wider band 10 sqrt(eps)
/// max(1, ‖J‖_F) applies only to a defective cluster: eigenvalues within 2 x that band of
/// each other whose eigenvectors do not span them (numerical null space of J - μI smaller
/// than the cluster), reported as polynomial growth. A repeated non-defective eigenvalue
/// (C = alpha I) is judged at 1e-9 like a simple one.
///
/// `unknown` is the verdict only where nothing was computed (a loop too large to analyse);
/// the prediction then says why.
#include <Eigen/Core>
#include <complex>
#include <string>
#include <string_view>
#include <vector>

#include "dcoupling/core/integration_scheme.hpp"

namespace dcoupling {

enum class Verdict { stable, marginal, unstable, unknown };
/// "stable", "marginal", "unstable" or "unknown" (the strings of summary.json and roa.csv).
std::string_view to_string(Verdict verdict);

struct StabilityClassification {
  Verdict verdict = Verdict::unstable;
  /// Marginal with a defective eigenvalue on the imaginary axis: ‖x(t)‖ grows like a
  /// polynomial in t, not bounded (e.g. C = [[0, 5], [-5, 0]] in a formation).
  bool polynomial_growth = false;
  /// Largest real part among the eigenvalues that decide (0 when within the tolerance).
  double largest_real_part = 0.0;
  double scale = 1.0;                             ///< max(1, ‖J‖_F)
  double tolerance = 0.0;                         ///< 1e-9 scale: |Re λ| below is "on the axis"
  double cluster_tolerance = 0.0;  ///< 10 sqrt(eps) scale: a defective cluster's splitting allowed
  std::vector<std::complex<double>> eigenvalues;  ///< all of J's, sorted by real part, descending
  /// Indices into `eigenvalues` set aside (invariance zeros, e.g. rigid motions).
  std::vector<std::size_t> set_aside;
  /// Per eigenvalue: on the imaginary axis to rounding (its real part is taken as 0).
  std::vector<bool> on_axis;
  /// "stable", "marginal", "marginal (polynomial growth)" or "unstable".
  std::string describe() const;
};

/// Classifies x' = J x. `invariant_zero_modes` eigenvalues nearest 0 are set aside first
/// (the rigid motions of a formation; 0 for homing).
StabilityClassification classify_stability(const Eigen::MatrixXd& J, int invariant_zero_modes = 0);

/// One diagonal block of a block-triangular J (a large formation's reduced loop,
/// analysis/formation_linearization.hpp): its eigenvalues count `multiplicity` times, and
/// the `invariant_zero_modes` of them nearest 0 (counted once) are set aside.
struct SpectralBlock {
  Eigen::MatrixXd matrix;
  int multiplicity = 1;
  int invariant_zero_modes = 0;
};
/// Classifies J from its diagonal blocks; `scale` is max(1, ‖J‖_F). Copies of a block are
/// decoupled (never one defective cluster), and eigenvalues of different blocks are taken
/// as not coupled into a Jordan chain. classify_stability(J, z) is the one-block case.
StabilityClassification classify_blocks(const std::vector<SpectralBlock>& blocks, double scale);

/// The chosen integrator at step dt on x' = J x, per eigenvalue z = dt λ: the amplification
/// R(z) = 1 + z (Euler) or 1 + z + z²/2 + z³/6 + z⁴/24 (RK4) must have |R(z)| < 1, decided on
/// |R|² - 1 = 2 Re w + |w|², w = R - 1, so a dt far below 1 / |λ| is judged exactly too.
struct IntegratorCheck {
  bool stable = false;               ///< |R(dt λ)| < 1 for every deciding eigenvalue
  /// The discretised loop's own verdict: unstable when some |R| > 1 + tolerance, marginal when
  /// some | |R| - 1 | <= tolerance, else stable (tolerance as the sampled loop's:
  /// 1e-9 max(1e-6, min(1, dt max(1, ‖J‖_F)))); unknown when the loop's verdict is.
  Verdict verdict = Verdict::unstable;
  double largest_stable_dt = 0.0;    ///< sup of dt' with |R(s λ)| < 1 for all s in (0, dt'] (0: none)
  double worst_amplification = 0.0;  ///< max |R(dt λ)|
  double worst_excess = 0.0;         ///< max |R(dt λ)|² - 1 (negative: every mode decays)
};

/// |R(z)| of one step of `integrator` on z' = λ z with z = dt λ.
double amplification(Integrator integrator, std::complex<double> z);
/// |R(z)|² - 1 without cancellation (negative: the step shrinks the mode).
double amplification_excess(Integrator integrator, std::complex<double> z);

/// Over the eigenvalues of `classification` that decide (the set-aside ones excluded).
IntegratorCheck check_integrator(const StabilityClassification& classification, Integrator integrator,
                                 double dt);
/// The same over any eigenvalues (λ with `on_axis` taken on the axis), `scale` = max(1, ‖J‖_F).
IntegratorCheck check_integrator(const std::vector<std::complex<double>>& eigenvalues,
                                 const std::vector<bool>& on_axis, double scale, Integrator integrator,
                                 double dt);

}  // namespace dcoupling
