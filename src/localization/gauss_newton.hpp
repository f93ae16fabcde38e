#pragma once
// Gauss-Newton with step halving on a small position (2 or 3 coordinates), shared by the range
// refinement (RangeLocalizer) and the TDoA fix (TdoaLocalizer): private to src/localization.
#include <Eigen/Cholesky>
#include <algorithm>

#include "dcoupling/localization/range_localizer.hpp"

namespace dcoupling::detail {

using SmallMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 3, 3>;

/// A normal matrix too close to singular to solve with (its smallest pivot below 1e-14 of the
/// largest, or of 1).
inline bool singular(const Eigen::LDLT<SmallMatrix>& ldlt) {
  return ldlt.info() != Eigen::Success ||
         !(ldlt.vectorD().minCoeff() > 1e-14 * std::max(1.0, ldlt.vectorD().maxCoeff()));
}

/// From x with cost c (finite): accumulate(x, normal, gradient) forms J^T W J and J^T W r at x,
/// cost(x) the weighted sum of squared residuals. Each iteration solves for the step, halves it
/// (at most 30 times) until the cost does not increase, and stops converged when no halving
/// descends or the step is below step_tolerance (1 + |x|); failed when the normal matrix is
/// (nearly) singular or the step not finite. x, c and iterations are updated; returns the status
/// (max_iterations when the loop ran out).
template <class Accumulate, class Cost>
RefineStatus gauss_newton_with_halving(SolvedPosition& x, double& c, int max_iterations,
                                       double step_tolerance, int& iterations, Accumulate&& accumulate,
                                       Cost&& cost) {
  const auto n = x.size();
  SmallMatrix normal(n, n);
  SolvedPosition gradient(n), step(n), trial(n);
  for (int it = 0; it < max_iterations; ++it) {
    if (c == 0.0) return RefineStatus::converged;
    normal.setZero();
    gradient.setZero();
    accumulate(x, normal, gradient);
    const Eigen::LDLT<SmallMatrix> ldlt(normal);
    if (singular(ldlt)) return RefineStatus::failed;
    step = ldlt.solve(gradient);
    if (!step.allFinite()) return RefineStatus::failed;
    ++iterations;
    // Backtrack until the cost does not increase (GN can overshoot far from the minimum).
    double scale = 1.0, trial_cost = 0.0;
    bool accepted = false;
    for (int halving = 0; halving < 30; ++halving, scale *= 0.5) {
      trial = x + scale * step;
      trial_cost = cost(trial);
      if (trial_cost <= c) {
        accepted = true;
        break;
      }
    }
    if (!accepted) return RefineStatus::converged;  // no descent along the step: a minimum to rounding
    const bool small = scale * step.norm() <= step_tolerance * (1.0 + x.norm());
    x = trial;
    c = trial_cost;
    if (small) return RefineStatus::converged;
  }
  return RefineStatus::max_iterations;
}

}  // namespace dcoupling::detail
