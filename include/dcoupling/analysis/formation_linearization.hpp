#pragma once
/// The formation loop X' = U(X) linearised at X_eq with exact distances: what `dcoupling
/// check` predicts before simulating. The paper proves no stability for the formation
/// controller; this is the local picture around the unrotated equilibrium.
///
/// Rigid motions of X_eq are equilibria (Corollary 6), so n(n+1)/2 eigenvalues are 0 by
/// invariance; the others decide local stability. For the distance-coupled law with
/// C = alpha I they come out as 2 alpha (n(n+1)/2 times: the affine deformations) and alpha
/// (n(m - n - 1) times), for every X_eq; tests/unit/test_formation_linearization.cpp checks it.
/// For the gradient law the Jacobian is -2k R^T R, R the rigidity matrix at X_eq.
#include <Eigen/Core>
#include <complex>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "dcoupling/analysis/sampled_loop.hpp"
#include "dcoupling/analysis/stability.hpp"
#include "dcoupling/control/agent_model.hpp"
#include "dcoupling/control/formation_laws.hpp"
#include "dcoupling/core/integration_scheme.hpp"

namespace dcoupling {

struct FormationLinearization {
  /// dvec(U)/dvec(X) at X_eq, n m x n m; vec stacks agents: agent k at rows n k .. n k + n - 1.
  /// Empty when `reduced`.
  Eigen::MatrixXd jacobian;
  /// Beyond kMaxLinearizedCoordinates (distance-coupled law): J is block triangular on the
  /// affine fields (v_k = P y_k + p, n(n+1) of them, J-invariant) and the quotient, where it
  /// acts as I ⊗ M (M = C L(Y)); `blocks` holds J's diagonal blocks, {J_affine, 1, rigid
  /// modes} and {M, m - n - 1, 0}, and every eigenvalue comes from them in O(m n² + n⁶).
  bool reduced = false;
  std::vector<SpectralBlock> blocks;
  double jacobian_norm = 0.0;  ///< ‖J‖_F
  /// The matrix classified: the jacobian lifted to the problem's agent model
  /// (AgentModel::closed_loop_matrix; the jacobian itself unless double integrator).
  Eigen::MatrixXd closed_loop_matrix;
  /// Of closed_loop_matrix, sorted by real part, descending; when `reduced`, only the
  /// kListedEigenvalues rightmost with the rigid modes set aside (stability holds all of them).
  std::vector<std::complex<double>> eigenvalues;
  std::size_t eigenvalue_count = 0;  ///< how many closed_loop_matrix has (n m, 2 n m for a double integrator)
  int dimension = 0;                 ///< n
  int rigid_modes = 0;                            ///< n(n+1)/2 eigenvalues that are 0 by invariance
  /// Largest real part once the rigid_modes eigenvalues nearest 0 are set aside.
  double largest_transverse_real_part = 0.0;
  /// The shared classifier (analysis/stability.hpp) with the rigid modes set aside.
  StabilityClassification stability;
  Verdict verdict = Verdict::unstable;
  /// verdict == stable: every other real part < 0 beyond rounding.
  bool locally_stable = false;
  /// verdict == marginal: on the imaginary axis to rounding (a flexible graph, a skew gain);
  /// stability.polynomial_growth when defective.
  bool marginal = false;
};

/// n m at most this: the dense O((n m)^3) linearisation; beyond it the distance-coupled law's
/// is reduced (FormationLinearization::reduced) and the gradient law's is not computed.
inline constexpr int kMaxLinearizedCoordinates = 400;
/// How many eigenvalues a reduced linearisation lists (the rightmost).
inline constexpr std::size_t kListedEigenvalues = 10;
inline bool linearization_affordable(int dimension, int agents) {
  return dimension * agents <= kMaxLinearizedCoordinates;
}
/// Whether linearize_formation computes this law's group (dense or reduced): every
/// distance-coupled group, a gradient group up to kMaxLinearizedCoordinates.
bool linearization_affordable(const FormationLawVariant& law);
/// Why not, in words, when !linearization_affordable(law) (the `unknown` verdict's reason).
std::string linearization_skipped_reason(const FormationLawVariant& law);

/// The gradient law's framework at X_eq: the rank of its rigidity matrix and the rank that
/// makes it infinitesimally rigid (GradientFormation::rigidity_rank, one SVD).
struct FrameworkRigidity {
  int rank = 0;
  int rigid_rank = 0;
  bool rigid() const { return rank == rigid_rank; }
};
/// nullopt when !linearization_affordable: the SVD costs O(|E| (n m)²), computed for the
/// groups whose linearisation is computed too (`check`, `run`, summary.json).
std::optional<FrameworkRigidity> framework_rigidity(const GradientFormation& law);

/// Cost O((n m)^3): meant for groups with n m in the hundreds at most. `model`: the agents'
/// body; a double integrator decides on the lifted matrix (AgentModel::closed_loop_matrix).
FormationLinearization linearize_formation(const FormationLawVariant& law, const AgentModel& model = {});

/// The same at another equilibrium `at` (n x m) congruent to X_eq, e.g. R X_eq + r, the
/// one a start rotated by R meets. Distance-coupled: U(R X) = C (X̃(X) - X_eq), so the
/// Jacobian there is J (I ⊗ Rᵀ) and its spectrum that of a loop like C Rᵀ. Gradient:
/// U(R X) = R U(X), the same spectrum as at X_eq.
FormationLinearization linearize_formation(const FormationLawVariant& law, const Eigen::MatrixXd& at,
                                           const AgentModel& model = {});

/// The band of rotations θ of the equilibrium R(θ) X_eq (2-D) for which the loop (continuous,
/// or sampled at control's period and delay; the agents' body) is stable: the group's rotation
/// is neutral, so a perturbed start meets X_eq rotated by some θ, and the loop there is
/// J (I ⊗ R(θ)ᵀ) (distance-coupled; docs/theory.md, "Rotated equilibria"). The band is the
/// connected set of stable θ around `seed_deg` (the start's Kabsch rotation), or around 0 when the
/// loop is not stable at seed_deg.
struct StableRotationBand {
  bool computed = false;   ///< false: no band (`note` says why)
  double lower_deg = 0.0;  ///< lower <= upper; the ends may pass ±180 (a band across 180°)
  double upper_deg = 0.0;
  bool full_circle = false;     ///< stable at every θ (the gradient law; then [-180, 180])
  double grown_from_deg = 0.0;  ///< seed_deg, or 0 when the loop is not stable there
  std::string note;             ///< why no band, when !computed
  /// Degrees from θ to the nearer end: > 0 inside the band, < 0 outside (+inf on a full circle).
  double margin_deg(double theta_deg) const;
};

/// A start closer than this (degrees) to an end of the band, or outside it, is warned about
/// (`check`, `run`, summary.json `warnings`): the rotation is neutral, so noise or a transient
/// can turn the group by a few degrees.
inline constexpr double kRotationBandWarningDegrees = 3.0;

/// The band is computed when the loop (state_size(n) m rows: n m, 2 n m for a double
/// integrator) has at most this many coordinates: some 20 to 60 linearisations, and the
/// m - 3-fold eigenvalues α e^{±iθ} of larger groups come out of the dense eigensolver with
/// spurious verdicts at isolated θ (seen at m = 100), which the march would take for an end.
inline constexpr int kMaxRotationBandLoopSize = 100;

/// Marching from the seed in steps of |margin| / ρ(J) (at least 0.05°, at most 10°: an unstable
/// gap narrower than the step can be missed) to the first θ that is not stable, then regula
/// falsi on the margin to 1e-9° at each end: some 20 to 60 evaluations, each one linearisation
/// O((n m)^3) (the gradient law: one, U(R X) = R U(X) makes every θ alike). Absent (`note`
/// says why) for n != 2 (a rotation is not one angle), when !linearization_affordable or
/// the loop exceeds kMaxRotationBandLoopSize, and when stable neither at seed_deg nor at 0.
StableRotationBand stable_rotation_band(const FormationLawVariant& law, const AgentModel& model,
                                        const SampledControl& control, double seed_deg);

/// The sampled-data loop on a linearisation's Jacobian (dense or reduced), rigid motions set aside.
SampledLoop sampled_loop(const FormationLinearization& linearization, const AgentModel& model);

/// The reduced form (FormationLinearization::reduced) at any size, O(m n² + n⁶): what
/// linearize_formation uses for the distance-coupled law beyond kMaxLinearizedCoordinates.
FormationLinearization linearize_reduced(const DistanceCoupledFormation& law, const Eigen::MatrixXd& at,
                                         const AgentModel& model = {});

/// What `check`, `run` and summary.json predict for a formation scenario
/// (studies/formation_prediction.hpp reads the start from the scenario).
struct FormationPrediction {
  FormationLinearization at_target;  ///< at X_eq
  /// At R X_eq + r when start.rotation R is not the identity: the equilibrium the run meets.
  std::optional<FormationLinearization> at_start;
  Eigen::MatrixXd start_equilibrium;  ///< R X_eq + r (X_eq when the start is not rotated)
  IntegratorCheck integrator;         ///< the scenario's integrator and dt on deciding()
  /// control.period set: the sampled-data loop x_{k+1} = x_k + T J (x_{k-d} - x_eq) (lifted to
  /// the model) on deciding()'s Jacobian, rigid motions set aside; it then decides.
  std::optional<SampledLoopPrediction> sampled;
  /// 2-D: the start's rotation θ (degrees, of R in R X_eq + r) and the stable band around it.
  std::optional<double> start_rotation_deg;
  StableRotationBand rotation_band;
  const FormationLinearization& deciding() const { return at_start ? *at_start : at_target; }
  Verdict deciding_verdict() const { return sampled ? sampled->verdict : deciding().verdict; }
};

/// At X_eq, and at `start_equilibrium` too when given (the rotated start's R X_eq + r);
/// the integrator check on the deciding one. nullopt when !linearization_affordable
/// (n m > kMaxLinearizedCoordinates).
std::optional<FormationPrediction> predict_formation(const FormationLawVariant& law,
                                                     const std::optional<Eigen::MatrixXd>& start_equilibrium,
                                                     Integrator integrator, double dt,
                                                     const AgentModel& model = {},
                                                     const SampledControl& control = {});

}  // namespace dcoupling
