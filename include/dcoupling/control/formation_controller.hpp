#pragma once
/// Distance-coupled formation control (§ distance-coupled formation control):
///   h(x_k) = vstack(d^2(x_k, x_i) - d^2(x_k, x_j)),  (i, j) in I   (eq:formation_distance-coupling)
///   X̃ = K (H(X) - B),  B = b 1^T                                  (eq:formation_position)
///   U(X) = C (K (H(X) - B) - X_eq)                                 (eq:formation_control)
/// The target formation X_eq is also the anchor set, so A, b, K come from X_eq.
///
/// Three ways to the same U, cheapest last:
///  (a) The literal form (oracles::LiteralFormationController, a test oracle outside the library):
///      H is |I| x m, K (H - B) as written; O(|I| m n) per call.
///  (b) estimate_agent(): agent k's own measured distances d_k (possibly noisy),
///      x̃_k = W d_k^2 + c (the estimator's closed form): O(m n) per agent, O(m^2 n) per group.
///  (c) estimate_exact(): with exact distances d_i^2 = |x_k - x_i|^2, and W 1 = 0 (each pair
///      row of the incidence matrix sums to zero), so the |x_k|^2 term cancels:
///        x̃_k = W d^2 + c = L(X) x_k + W q(X) + c,   L(X) = -2 W X^T,  q_i = |x_i|^2.
///      For all pairs W = -1/2 S^{-1} (A - ā 1^T), so L(X) = S^{-1} M(X), M = sum_i (a_i - ā) x_i^T
///      (docs/theory.md §4.1). Every estimate is the same affine map of the agent's own position: O(m n^2).
///      It is evaluated on the centred positions Y = X - x̄ 1^T (the estimate is translation
///      invariant), so rounding scales with the formation's size, not its distance from 0.
#include <Eigen/Core>
#include <string_view>
#include <utility>
#include <vector>

#include "dcoupling/estimation/distance_coupled_estimator.hpp"
#include "dcoupling/estimation/pair_set.hpp"

namespace dcoupling {

/// Buffers for one group update, sized once for n x m; the (b) and (c) paths never allocate.
struct FormationWorkspace {
  FormationWorkspace(int dimension, int agent_count);

  Eigen::VectorXd distances;        ///< m: one agent's measured distances to every agent
  Eigen::VectorXd centroid;         ///< x̄, n
  Eigen::MatrixXd centred;          ///< Y = X - x̄ 1^T, n x m
  Eigen::VectorXd squared_norms;    ///< q_i = |y_i|^2, m
  Eigen::MatrixXd estimate_linear;  ///< L(X), n x n
  Eigen::VectorXd estimate_offset;  ///< W q(Y) + c, n
  /// 8 (m - 1): the range noise of 8 agents drawn side by side, draw i of agent k0 + r at
  /// (i, r) row-major (measured_formation_estimates with uniform noise)
  Eigen::VectorXd noise_lanes;
};

/// The estimate source of a formation (eq:formation_position): every agent's x̃_k from its
/// ranges to the others, with the target formation X_eq as the anchors. It is not a law: any
/// law that feeds back on the estimates holds one (the distance-coupled law, U = C (X̃ - X_eq);
/// the simulator forms X̃ through it under every noise model, dropouts included).
class FormationEstimator {
 public:
  /// target: X_eq, n x m, one agent per column (m >= n + 1, not affinely dependent).
  /// Throws InvalidInput (field "formation" or "pairs").
  explicit FormationEstimator(Eigen::MatrixXd target, PairSet pairs = PairSet::all_pairs());

  int dimension() const { return estimator_.dimension(); }
  int agent_count() const { return estimator_.anchor_count(); }
  const Eigen::MatrixXd& target() const { return estimator_.anchors(); }
  const DistanceCoupledEstimator& estimator() const { return estimator_; }

  /// (b) Agent k's estimate from its own m measured distances (entry k is its distance to
  /// itself, 0): x̃_k = W d_k^2 + c. O(m n), never allocates.
  template <class Distances, class Estimate>
  void estimate_agent(const Eigen::MatrixBase<Distances>& distances,
                      const Eigen::MatrixBase<Estimate>& estimate_out) const noexcept {
    estimator_.estimate(distances, estimate_out);
  }

  /// (c) Every agent's estimate with exact distances: X̃ = L(X) Y + (W q(Y) + c) 1^T.
  /// positions: X, n x m; estimates_out: n x m (not aliasing positions). O(m n^2), never allocates.
  void estimate_exact(const Eigen::MatrixXd& positions, FormationWorkspace& workspace,
                      Eigen::MatrixXd& estimates_out) const noexcept;

 private:
  DistanceCoupledEstimator estimator_;
};

/// The constant description of the distance-coupled formation controller: the formation's
/// estimate source and the feedback U = C (X̃ - X_eq) on it.
class DistanceCoupledFormation {
 public:
  static constexpr std::string_view name = "distance-coupled";  ///< controller.law
  static constexpr bool has_estimates = true;                   ///< it forms X̃
  /// target: X_eq, n x m, one agent per column (m >= n + 1, not affinely dependent);
  /// gain: C, n x n (the paper: C = alpha I, alpha < 0). Throws std::invalid_argument.
  DistanceCoupledFormation(Eigen::MatrixXd target, Eigen::MatrixXd gain,
                           PairSet pairs = PairSet::all_pairs());
  DistanceCoupledFormation(Eigen::MatrixXd target, double alpha, PairSet pairs = PairSet::all_pairs());

  int dimension() const { return estimates_.dimension(); }
  int agent_count() const { return estimates_.agent_count(); }
  const Eigen::MatrixXd& target() const { return estimates_.target(); }
  const Eigen::MatrixXd& gain() const { return gain_; }
  const FormationEstimator& formation_estimator() const { return estimates_; }
  const DistanceCoupledEstimator& estimator() const { return estimates_.estimator(); }

  /// formation_estimator()'s (b) and (c).
  template <class Distances, class Estimate>
  void estimate_agent(const Eigen::MatrixBase<Distances>& distances,
                      const Eigen::MatrixBase<Estimate>& estimate_out) const noexcept {
    estimates_.estimate_agent(distances, estimate_out);
  }
  void estimate_exact(const Eigen::MatrixXd& positions, FormationWorkspace& workspace,
                      Eigen::MatrixXd& estimates_out) const noexcept {
    estimates_.estimate_exact(positions, workspace, estimates_out);
  }

  /// U = C (X̃ - X_eq) (eq:formation_control); estimates and command_out n x m. Never allocates.
  void command(const Eigen::MatrixXd& estimates, Eigen::MatrixXd& command_out) const noexcept;

  /// dvec(U)/dvec(X) at `at` (n x m) with exact distances, n m x n m (agent k at rows n k ..
  /// n k + n - 1). U is quadratic in X there, so a central difference is exact. O((n m)^2 m n).
  Eigen::MatrixXd jacobian(const Eigen::MatrixXd& at) const;

  /// The same Jacobian in factored form, O(m n²) (docs/theory.md §7): with Y = at - ȳ 1ᵀ,
  /// x̃_k = L(Y) y_k + W q(Y) + c and W 1 = 0, moving agent j by v_j moves every estimate by
  /// an affine field, so  (J v)_k = M v_k + Σ_j u_j (y_k - y_j)ᵀ v_j,  M = C L(Y), u_j = -2 C w_j.
  struct JacobianFactors {
    Eigen::MatrixXd loop;      ///< M = C L(Y), n x n: what every agent's own coordinates see
    Eigen::MatrixXd coupling;  ///< u_j = -2 C w_j as columns, n x m
    Eigen::MatrixXd centred;   ///< Y, n x m
    /// J v with v as n x m (agent k's column); O(m n²).
    Eigen::MatrixXd apply(const Eigen::MatrixXd& v) const;
    /// ‖J‖_F² = m ‖M‖_F² + Σ_j ‖u_j‖² (tr YYᵀ + m |y_j|²).
    double frobenius_norm() const;
  };
  JacobianFactors jacobian_factors(const Eigen::MatrixXd& at) const;

 private:
  FormationEstimator estimates_;
  Eigen::MatrixXd gain_;
  Eigen::MatrixXd gain_times_target_;  ///< C X_eq, so U = C X̃ - C X_eq needs no temporary
};

}  // namespace dcoupling
