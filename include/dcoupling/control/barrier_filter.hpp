#pragma once
/// Decentralised barrier-certificate collision avoidance (docs/theory.md §8): each agent
/// filters its law's command u_nom through its own small QP
///
///     min |u - u_nom|^2   s.t.   -2 e_ijᵀ u <= (γ/2) h_ij   (its k nearest neighbours j)
///                                 ±u_c <= γ h_c              (the arena's walls)
///
/// with h_ij = |e_ij|^2 - D^2, e_ij = p_i - p_j as agent i knows it, D = 2 (radius + margin +
/// body_margin). Each agent takes half of each pairwise constraint, so when both sides keep
/// theirs the pair keeps -2 eᵀ(u_i - u_j) <= γ h (the decentralised form of Wang, Ames and
/// Egerstedt). The class-K function is linear (γ h, not rps's γ h³): with the command held over a
/// step of dt, h(k+1) = h + 2 dt eᵀΔu + dt² |Δu|² >= (1 - γ dt) h(k), so γ dt <= 1 keeps h >= 0
/// at every step for the single integrator (a cubic one gives no such bound for large h).
/// The QP is solved exactly by enumerating active sets of at most n rows (the optimum of a
/// strictly convex QP in n-D has a KKT active set of at most n independent rows); the first
/// candidate with multipliers >= 0 that satisfies every row is the optimum. Deterministic,
/// no allocation; n = 2 or 3.
#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "dcoupling/core/argument_checks.hpp"

namespace dcoupling {

/// What a `safety:` block says, plus what the body adds (body_margin: the simulators set it).
struct BarrierFilterOptions {
  double radius = 0.0;       ///< r, metres: each agent is a disc (ball); a pair collides below 2 r
  double gamma = 5.0;        ///< 1/s, the linear class-K gain; needs gamma dt <= 1 (validate)
  double margin = 0.0;       ///< metres added to r in the barrier (the estimate's error bound, §8.3)
  double body_margin = 0.0;  ///< metres added by the body (double integrator's braking term, §8.4)
  int neighbours = 8;        ///< k: the nearest others (as the agent knows them) each agent constrains
  Eigen::VectorXd lower{}, upper{};  ///< the arena box (n each); empty: no walls

  bool has_boundary() const { return lower.size() > 0; }
  /// r' = radius + margin + body_margin: the disc the barrier keeps apart and inside the walls.
  double inflated_radius() const { return radius + margin + body_margin; }
  /// D = 2 r'.
  double barrier_distance() const { return 2.0 * inflated_radius(); }
  /// Throws InvalidInput (field "safety.<key>") for a value out of range, walls of the wrong
  /// size or closer than 2 r', and gamma dt > 1.
  void validate(int dimension, double dt) const;
};

enum class BarrierQpStatus { unconstrained, constrained, infeasible };

/// The QP min |u - nominal|^2 s.t. rows.col(l)ᵀ u <= bounds[l], l < count (rows n x >= count,
/// n = 1..3). Writes the optimum into u_out; infeasible leaves u_out untouched. A row is met
/// within tolerance * (1 + |b| + |a| |u|). Never allocates.
BarrierQpStatus solve_barrier_qp(const Eigen::Ref<const Eigen::MatrixXd>& rows,
                                 const Eigen::Ref<const Eigen::VectorXd>& bounds, int count,
                                 const Eigen::Ref<const Eigen::VectorXd>& nominal,
                                 Eigen::Ref<Eigen::VectorXd> u_out, double tolerance = 1e-12) noexcept;

/// A uniform grid over points (n = 2 or 3) for the k-nearest query; buffers sized once.
class NeighbourGrid {
 public:
  NeighbourGrid() = default;
  NeighbourGrid(int dimension, int agents);
  /// Bins the columns of `points` (n x m); the box also covers the columns of `also` (n x m',
  /// may be empty). Non-finite points are left out. Never allocates.
  void build(const Eigen::MatrixXd& points, const Eigen::MatrixXd& also) noexcept;
  /// The (at most) k columns of the built points nearest to `from`, `skip` excluded, ascending
  /// by distance (ties by index): indices in index_out, squared distances in d2_out (room for
  /// k each). Returns how many. Never allocates.
  int nearest(const Eigen::MatrixXd& points, const Eigen::Ref<const Eigen::VectorXd>& from, Eigen::Index skip,
              int k, int* index_out, double* d2_out) const noexcept;

 private:
  int n_ = 2, m_ = 0;
  double cell_ = 1.0;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  int cells_[3] = {1, 1, 1};
  std::vector<int> cell_of_, start_, order_;
  int cell_index(const double* p, int* coordinates) const noexcept;
};

/// Per step: how many agents' QPs had an active row, and how many were infeasible.
struct BarrierStepStatistics {
  int constrained = 0;
  int infeasible = 0;
};

/// The group filter's buffers (n = 2 or 3, m agents), sized once.
struct BarrierWorkspace {
  BarrierWorkspace() = default;
  BarrierWorkspace(int dimension, int agents, const BarrierFilterOptions& options);
  NeighbourGrid grid;
  Eigen::MatrixXd rows;    ///< n x (k + 2 n)
  Eigen::VectorXd bounds;  ///< k + 2 n
  Eigen::VectorXd relative, nominal, out;
  std::vector<int> index;
  std::vector<double> d2;
  std::vector<unsigned char> infeasible;  ///< per agent, this step
};

/// Filters every agent's command. own (n x m): agent i's view of its own barrier point (its
/// estimate); known (n x m): the barrier points as the others know them (broadcast, possibly
/// late). Agent i's neighbours are the k nearest columns of `known` to own.col(i); for each,
/// relative(i, j, e) receives e = own_i - known_j and may refine it (the measured range).
/// Agents with moving[i] == 0 are not filtered (their commands are left). commands (n x m)
/// in, filtered out; an infeasible agent's column gets safest(i, column) and is counted.
/// Never allocates (the callables must not).
template <class Relative, class Safest>
BarrierStepStatistics filter_commands(const BarrierFilterOptions& options, BarrierWorkspace& ws,
                                      const Eigen::MatrixXd& own, const Eigen::MatrixXd& known,
                                      const unsigned char* moving, Relative&& relative, Safest&& safest,
                                      Eigen::MatrixXd& commands) noexcept {
  const Eigen::Index n = own.rows(), m = own.cols();
  DCOUPLING_CHECK_ARGUMENT_SHAPE(known, n, m);
  DCOUPLING_CHECK_ARGUMENT_SHAPE(commands, n, m);
  BarrierStepStatistics stats;
  const double D = options.barrier_distance(), D2 = D * D, r = options.inflated_radius();
  const double half_gamma = 0.5 * options.gamma;
  ws.grid.build(known, own);
  for (Eigen::Index i = 0; i < m; ++i) {
    ws.infeasible[static_cast<std::size_t>(i)] = 0;
    if (moving && !moving[i]) continue;
    if (!own.col(i).allFinite()) continue;
    const int found =
        ws.grid.nearest(known, own.col(i), i, options.neighbours, ws.index.data(), ws.d2.data());
    int q = 0;
    for (int l = 0; l < found; ++l) {
      const Eigen::Index j = ws.index[static_cast<std::size_t>(l)];
      ws.relative = own.col(i) - known.col(j);
      relative(i, j, ws.relative);
      const double h = ws.relative.squaredNorm() - D2;
      ws.rows.col(q) = -2.0 * ws.relative;
      ws.bounds[q] = half_gamma * h;
      ++q;
    }
    if (options.has_boundary()) {
      for (Eigen::Index c = 0; c < n; ++c) {
        // h = p_c - (lower_c + r') >= 0 and (upper_c - r') - p_c >= 0; walls do not move: the whole γ h.
        ws.rows.col(q).setZero();
        ws.rows(c, q) = -1.0;
        ws.bounds[q] = options.gamma * (own(c, i) - options.lower[c] - r);
        ++q;
        ws.rows.col(q).setZero();
        ws.rows(c, q) = 1.0;
        ws.bounds[q] = options.gamma * (options.upper[c] - r - own(c, i));
        ++q;
      }
    }
    ws.nominal = commands.col(i);
    const BarrierQpStatus status = solve_barrier_qp(ws.rows, ws.bounds, q, ws.nominal, ws.out);
    if (status == BarrierQpStatus::infeasible) {
      ++stats.infeasible;
      ws.infeasible[static_cast<std::size_t>(i)] = 1;
      safest(i, commands.col(i));
      continue;
    }
    if (status == BarrierQpStatus::constrained) ++stats.constrained;
    commands.col(i) = ws.out;
  }
  return stats;
}

}  // namespace dcoupling
