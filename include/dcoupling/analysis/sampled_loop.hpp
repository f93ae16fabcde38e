#pragma once
/// The sampled-data loop with delay (control.period T, control.delay d): what decides
/// stability when the controller runs every T seconds with a zero-order hold.
///
/// Around the equilibrium the continuous loop is ż = F z + G u with u = K z (single
/// integrator and a unicycle's ranging point: z = x - x*, F = 0, G = I, K = J, the
/// single-integrator loop matrix: C Tᵀ for homing, the formation Jacobian for formations;
/// double integrator: z = (x - x*, v), F = [[0, I], [0, -D]], G = [[0], [I]], K = [J, 0]).
/// The exact zero-order-hold discretisation Φ = e^{F T}, Γ = ∫_0^T e^{F s} ds G gives
///     z_{k+1} = Φ z_k + Γ K z_{k-d},
/// lifted over the delay as w_k = (z_k, K z_{k-1}, ..., K z_{k-d}) (size s + q d); the
/// single integrator's is the companion form of x_{k+1} = x_k + T J (x_{k-d} - x_eq). The
/// loop is Schur stable when every eigenvalue of the lifted matrix has modulus < 1.
///
/// When the blocks commute with J (single integrator, unicycle, double integrator with
/// D = δ I) the lifted matrix's characteristic polynomial factors over J's eigenvalues λ,
/// so each distinct λ is one small lifted loop (first order: z^d (z - 1) - T λ); a general
/// D is lifted whole (small problems only).
#include <Eigen/Core>
#include <complex>
#include <optional>
#include <string>
#include <vector>

#include "dcoupling/analysis/stability.hpp"
#include "dcoupling/control/agent_model.hpp"
#include "dcoupling/control/sampled_control.hpp"

namespace dcoupling {

/// The largest delay the delay margin searches (in periods), and the largest lifted matrix
/// (per mode) it builds for it.
inline constexpr int kMaxSearchedDelay = 128;
inline constexpr int kMaxSearchedLiftedSize = 200;
/// The largest lifted matrix evaluate() builds: one mode's (s + q d square); beyond it the
/// verdict is `unknown` and the note says the size and this limit.
inline constexpr int kMaxLiftedSize = 400;

struct SampledLoopPrediction {
  double period = 0.0;
  int delay = 0;
  /// Of the lifted loop, sorted by modulus, descending (set-aside ones included).
  std::vector<std::complex<double>> eigenvalues;
  /// Per eigenvalue: one of a mode set aside by invariance (a formation's rigid motions).
  std::vector<bool> set_aside;
  double spectral_radius = 0.0;  ///< max |z| over the deciding eigenvalues
  /// | |z| - 1 | below: on the unit circle; 1e-9 max(1, ‖lifted‖) min(1, T max(1, ‖J‖)). The
  /// wider 10 sqrt(eps) max(1, ‖lifted‖) only for a defective cluster of one mode's roots.
  double tolerance = 0.0;
  /// unknown (spectral_radius NaN) only when a lifted matrix would pass kMaxLiftedSize.
  Verdict verdict = Verdict::unstable;
  /// sup of T' such that every period in (0, T'] is Schur stable at this delay (where the
  /// spectral radius crosses 1, refined past the tolerance band); 0: none;
  /// +inf: stable over every period searched (up to period_search_limit).
  double largest_stable_period = 0.0;
  double period_search_limit = 0.0;
  /// Largest d' with every delay 0..d' Schur stable at this period; -1: not even d = 0.
  int largest_stable_delay = -1;
  int delay_search_limit = 0;        ///< the largest delay searched (kMaxSearchedDelay or less)
  bool delay_search_capped = false;  ///< still stable at delay_search_limit
  bool margins_computed = false;     ///< false when the loop is too large to search
  std::string note;                  ///< what was lifted, in words
};

/// The continuous loop's pieces, built once; evaluated at any (T, d).
class SampledLoop {
 public:
  /// position_loop: J (n m x n m; n x n for homing, C Tᵀ); dimension: n; the eigenvalues of J
  /// nearest 0, invariant_zero_modes of them (rigid motions), are set aside.
  SampledLoop(const Eigen::MatrixXd& position_loop, const AgentModel& model, int dimension,
              int invariant_zero_modes = 0);
  /// The same from the diagonal blocks of a block-triangular position loop (classify_blocks);
  /// a block of k n rows is k (virtual) agents, so D acts on it as I_k ⊗ D. `scale`: max(1, ‖J‖_F).
  SampledLoop(const std::vector<SpectralBlock>& position_blocks, double scale, const AgentModel& model,
              int dimension);

  /// The lifted loop's eigenvalues and verdict at period T > 0, delay d >= 0.
  SampledLoopPrediction evaluate(double period, int delay) const;
  /// evaluate() plus the largest stable period (at d) and delay (at T).
  SampledLoopPrediction predict(const SampledControl& control) const;

  /// The one lifted matrix (general D; or one mode's, for tests): [[Φ, 0, .., Γ], [K, 0, ..], shift].
  static Eigen::MatrixXcd lifted_matrix(const Eigen::MatrixXd& F, const Eigen::MatrixXd& G,
                                        const Eigen::MatrixXcd& K, double period, int delay);
  /// e^{A}, scaling and squaring with a Taylor series.
  static Eigen::MatrixXd exponential(const Eigen::MatrixXd& A);

 private:
  struct Mode {
    Eigen::MatrixXd F, G;  ///< continuous plant, s x s and s x q
    Eigen::MatrixXcd K;    ///< q x s
    int multiplicity = 1;
    bool set_aside = false;
    int roots_set_aside_near_one = 0;  ///< the whole-lifted case: rigid motions' z = 1
  };
  bool stable_at(double period, int delay) const;
  std::vector<Mode> modes_;
  double reach_ = 1.0;                ///< the period scan's first reach (2.5 x this)
  double loop_scale_ = 1.0;           ///< max(1, |J|_F): the tolerance's scale at short periods
  std::string note_;
};

}  // namespace dcoupling
