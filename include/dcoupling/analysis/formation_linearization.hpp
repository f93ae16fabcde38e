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
#include <vector>

#include "dcoupling/sim/formation_simulation.hpp"

namespace dcoupling {

struct FormationLinearization {
  /// dvec(U)/dvec(X) at X_eq, n m x n m; vec stacks agents: agent k at rows n k .. n k + n - 1.
  Eigen::MatrixXd jacobian;
  std::vector<std::complex<double>> eigenvalues;  ///< all n m, sorted by real part, descending
  int rigid_modes = 0;                            ///< n(n+1)/2 eigenvalues that are 0 by invariance
  /// Largest real part once the rigid_modes eigenvalues nearest 0 are set aside.
  double largest_transverse_real_part = 0.0;
  /// largest_transverse_real_part < 0 beyond rounding; false when it is 0 (a flexible graph)
  /// or positive (expect divergence from near X_eq).
  bool locally_stable = false;
  /// |largest_transverse_real_part| within rounding of 0: neither stable nor unstable to first order.
  bool marginal = false;
};

/// Cost O((n m)^3): meant for groups with n m in the hundreds at most.
FormationLinearization linearize_formation(const FormationProblem& problem);

}  // namespace dcoupling
