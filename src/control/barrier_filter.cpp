#include "dcoupling/control/barrier_filter.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "dcoupling/core/invalid_input.hpp"

namespace dcoupling {
namespace {

// Every row met at u within the tolerance of its scale.
template <class U>
bool feasible(const Eigen::Ref<const Eigen::MatrixXd>& rows, const Eigen::Ref<const Eigen::VectorXd>& bounds,
              int count, const U& u, double tolerance) noexcept {
  const double u_norm = u.norm();
  for (int l = 0; l < count; ++l) {
    const double lhs = rows.col(l).dot(u);
    if (!(lhs <= bounds[l] + tolerance * (1.0 + std::abs(bounds[l]) + rows.col(l).norm() * u_norm)))
      return false;
  }
  return true;
}

// The candidate with active rows S (s <= 3 indices): u = nominal - A_S λ with
// (A_Sᵀ A_S) λ = A_Sᵀ nominal - b_S. False when the Gram matrix is singular (to 1e-12 of
// Hadamard's bound) or some λ < 0 (then it is not the optimum of any relaxation containing S).
template <class U>
bool candidate(const Eigen::Ref<const Eigen::MatrixXd>& rows, const Eigen::Ref<const Eigen::VectorXd>& bounds,
               const int* S, int s, const Eigen::Ref<const Eigen::VectorXd>& nominal, U& u) noexcept {
  double G[3][3], r[3], lambda[3];
  for (int a = 0; a < s; ++a) {
    r[a] = rows.col(S[a]).dot(nominal) - bounds[S[a]];
    for (int b = 0; b < s; ++b) G[a][b] = rows.col(S[a]).dot(rows.col(S[b]));
  }
  double diagonal = 1.0;
  for (int a = 0; a < s; ++a) diagonal *= G[a][a];
  if (!(diagonal > 0.0)) return false;
  if (s == 1) {
    lambda[0] = r[0] / G[0][0];
  } else if (s == 2) {
    const double det = G[0][0] * G[1][1] - G[0][1] * G[1][0];
    if (!(det > 1e-12 * diagonal)) return false;
    lambda[0] = (r[0] * G[1][1] - G[0][1] * r[1]) / det;
    lambda[1] = (G[0][0] * r[1] - r[0] * G[1][0]) / det;
  } else {
    // Cramer's rule on the 3 x 3 Gram matrix.
    auto det3 = [](const double M[3][3]) {
      return M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) -
             M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
             M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]);
    };
    const double det = det3(G);
    if (!(det > 1e-12 * diagonal)) return false;
    for (int c = 0; c < 3; ++c) {
      double M[3][3];
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) M[a][b] = b == c ? r[a] : G[a][b];
      lambda[c] = det3(M) / det;
    }
  }
  for (int a = 0; a < s; ++a)
    if (!(lambda[a] >= 0.0)) return false;
  u = nominal;
  for (int a = 0; a < s; ++a) u.noalias() -= lambda[a] * rows.col(S[a]);
  return true;
}

}  // namespace

void BarrierFilterOptions::validate(int dimension, double dt) const {
  if (dimension != 2 && dimension != 3)
    throw InvalidInput("safety", "a planar or spatial scenario (n = 2 or 3)", value_text(dimension) + "-D");
  if (!(radius > 0.0) || !std::isfinite(radius))
    throw InvalidInput("safety.radius", "a positive number of metres", number_text(radius));
  if (!(margin >= 0.0) || !std::isfinite(margin))
    throw InvalidInput("safety.margin", "a number of metres >= 0 or auto", number_text(margin));
  if (!(body_margin >= 0.0) || !std::isfinite(body_margin))
    throw InvalidInput("safety", "a finite braking margin (agent_model.max_speed)", number_text(body_margin));
  if (!(gamma > 0.0) || !std::isfinite(gamma))
    throw InvalidInput("safety.gamma", "a positive rate (1/s)", number_text(gamma));
  if (gamma * dt > 1.0 + 1e-12)
    throw InvalidInput("safety.gamma",
                       "gamma * simulation.dt <= 1 (the discrete-time barrier condition), so at most " +
                           number_text(1.0 / dt),
                       number_text(gamma));
  if (neighbours < 1) throw InvalidInput("safety.neighbours", "at least 1", value_text(neighbours));
  if (lower.size() != upper.size() || (has_boundary() && lower.size() != dimension))
    throw InvalidInput("safety.boundary", "two corners of " + value_text(dimension) + " coordinates",
                       value_text(lower.size()) + " and " + value_text(upper.size()));
  for (Eigen::Index c = 0; c < lower.size(); ++c)
    if (!(upper[c] - lower[c] > barrier_distance()) || !std::isfinite(lower[c]) || !std::isfinite(upper[c]))
      throw InvalidInput("safety.boundary", {static_cast<std::size_t>(c)},
                         "a box wider than 2 (radius + margin) = " + number_text(barrier_distance()),
                         number_text(upper[c] - lower[c]));
}

BarrierQpStatus solve_barrier_qp(const Eigen::Ref<const Eigen::MatrixXd>& rows,
                                 const Eigen::Ref<const Eigen::VectorXd>& bounds, int count,
                                 const Eigen::Ref<const Eigen::VectorXd>& nominal,
                                 Eigen::Ref<Eigen::VectorXd> u_out, double tolerance) noexcept {
  DCOUPLING_CHECK_ARGUMENT_SIZE(nominal.size(), rows.rows());
  DCOUPLING_CHECK_ARGUMENT_SIZE(u_out.size(), rows.rows());
  const int n = static_cast<int>(rows.rows());
  if (feasible(rows, bounds, count, nominal, tolerance)) {
    u_out = nominal;
    return BarrierQpStatus::unconstrained;
  }
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3, 1> u(n);
  int S[3];
  // Active sets by size, lexicographic within a size: the first KKT point found is the optimum
  // (strict convexity makes it unique), so the order only decides the work, never the answer.
  for (int s = 1; s <= std::min(n, count); ++s) {
    for (S[0] = 0; S[0] < count; ++S[0]) {
      if (s == 1) {
        if (candidate(rows, bounds, S, 1, nominal, u) && feasible(rows, bounds, count, u, tolerance)) {
          u_out = u;
          return BarrierQpStatus::constrained;
        }
        continue;
      }
      for (S[1] = S[0] + 1; S[1] < count; ++S[1]) {
        if (s == 2) {
          if (candidate(rows, bounds, S, 2, nominal, u) && feasible(rows, bounds, count, u, tolerance)) {
            u_out = u;
            return BarrierQpStatus::constrained;
          }
          continue;
        }
        for (S[2] = S[1] + 1; S[2] < count; ++S[2])
          if (candidate(rows, bounds, S, 3, nominal, u) && feasible(rows, bounds, count, u, tolerance)) {
            u_out = u;
            return BarrierQpStatus::constrained;
          }
      }
    }
  }
  return BarrierQpStatus::infeasible;
}

NeighbourGrid::NeighbourGrid(int dimension, int agents)
    : n_(dimension),
      m_(agents),
      cell_of_(static_cast<std::size_t>(agents)),
      order_(static_cast<std::size_t>(agents)) {
  // About one agent per cell: at most (ceil(m^(1/n)) + 1)^n cells.
  const int side = static_cast<int>(std::ceil(std::pow(std::max(agents, 1), 1.0 / dimension))) + 1;
  std::size_t cells = 1;
  for (int c = 0; c < dimension; ++c) cells *= static_cast<std::size_t>(side);
  start_.resize(cells + 1);
}

int NeighbourGrid::cell_index(const double* p, int* coordinates) const noexcept {
  int index = 0;
  for (int c = n_ - 1; c >= 0; --c) {
    const double x = (p[c] - origin_[c]) / cell_;
    int k = std::isfinite(x) ? static_cast<int>(std::floor(x)) : 0;
    k = std::clamp(k, 0, cells_[c] - 1);
    coordinates[c] = k;
    index = index * cells_[c] + k;
  }
  return index;
}

void NeighbourGrid::build(const Eigen::MatrixXd& points, const Eigen::MatrixXd& also) noexcept {
  DCOUPLING_CHECK_ARGUMENT_SIZE(points.cols(), m_);
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  bool any = false;
  auto cover = [&](const Eigen::MatrixXd& P) {
    for (Eigen::Index k = 0; k < P.cols(); ++k) {
      if (!P.col(k).allFinite()) continue;
      for (int c = 0; c < n_; ++c) {
        lo[c] = any ? std::min(lo[c], P(c, k)) : P(c, k);
        hi[c] = any ? std::max(hi[c], P(c, k)) : P(c, k);
      }
      any = true;
    }
  };
  cover(points);
  cover(also);
  const int side = static_cast<int>(std::ceil(std::pow(std::max(m_, 1), 1.0 / n_)));
  double extent = 0.0;
  for (int c = 0; c < n_; ++c) extent = std::max(extent, hi[c] - lo[c]);
  cell_ = extent > 0.0 ? extent / side : 1.0;
  std::size_t cells = 1;
  for (int c = 0; c < n_; ++c) {
    origin_[c] = lo[c];
    cells_[c] = std::clamp(static_cast<int>((hi[c] - lo[c]) / cell_) + 1, 1, side + 1);
    cells *= static_cast<std::size_t>(cells_[c]);
  }
  // Counting sort of the agents by cell.
  std::fill(start_.begin(), start_.begin() + static_cast<std::ptrdiff_t>(cells) + 1, 0);
  int coordinates[3];
  for (int k = 0; k < m_; ++k) {
    if (!points.col(k).allFinite()) {
      cell_of_[static_cast<std::size_t>(k)] = -1;
      continue;
    }
    const int cell = cell_index(points.col(k).data(), coordinates);
    cell_of_[static_cast<std::size_t>(k)] = cell;
    ++start_[static_cast<std::size_t>(cell) + 1];
  }
  for (std::size_t c = 0; c < cells; ++c) start_[c + 1] += start_[c];
  // Fill in index order (stable), using cell_of_'s count as a cursor via a second pass.
  for (int k = 0; k < m_; ++k) {
    const int cell = cell_of_[static_cast<std::size_t>(k)];
    if (cell < 0) continue;
    order_[static_cast<std::size_t>(start_[static_cast<std::size_t>(cell)]++)] = k;
  }
  // start_[c] now holds the end of cell c: shift back to starts.
  for (std::size_t c = cells; c > 0; --c) start_[c] = start_[c - 1];
  start_[0] = 0;
}

int NeighbourGrid::nearest(const Eigen::MatrixXd& points, const Eigen::Ref<const Eigen::VectorXd>& from,
                           Eigen::Index skip, int k, int* index_out, double* d2_out) const noexcept {
  if (k <= 0 || m_ == 0) return 0;
  int home[3] = {0, 0, 0};
  cell_index(from.data(), home);
  int found = 0;
  auto offer = [&](int j) {
    if (j == skip) return;
    const double d2 = (points.col(j) - from).squaredNorm();
    if (found == k && !(d2 < d2_out[k - 1] || (d2 == d2_out[k - 1] && j < index_out[k - 1]))) return;
    int at = found < k ? found++ : k - 1;
    while (at > 0 && (d2 < d2_out[at - 1] || (d2 == d2_out[at - 1] && j < index_out[at - 1]))) {
      d2_out[at] = d2_out[at - 1];
      index_out[at] = index_out[at - 1];
      --at;
    }
    d2_out[at] = d2;
    index_out[at] = j;
  };
  auto visit_cell = [&](const int* c) {
    int index = 0;
    for (int a = n_ - 1; a >= 0; --a) index = index * cells_[a] + c[a];
    for (int s = start_[static_cast<std::size_t>(index)]; s < start_[static_cast<std::size_t>(index) + 1];
         ++s)
      offer(order_[static_cast<std::size_t>(s)]);
  };
  int max_ring = 0;
  for (int a = 0; a < n_; ++a) max_ring = std::max({max_ring, home[a], cells_[a] - 1 - home[a]});
  // `from` may lie outside its clamped home cell; rings are then measured from the cell, and
  // the stopping bound subtracts how far outside it lies.
  double outside = 0.0;
  for (int a = 0; a < n_; ++a) {
    const double lo = origin_[a] + home[a] * cell_, hi = lo + cell_;
    const double gap = from[a] < lo ? lo - from[a] : (from[a] > hi ? from[a] - hi : 0.0);
    outside = std::max(outside, gap);
  }
  for (int ring = 0; ring <= max_ring; ++ring) {
    int c[3];
    const int lo0 = std::max(home[0] - ring, 0), hi0 = std::min(home[0] + ring, cells_[0] - 1);
    const int lo1 = n_ > 1 ? std::max(home[1] - ring, 0) : 0,
              hi1 = n_ > 1 ? std::min(home[1] + ring, cells_[1] - 1) : 0;
    const int lo2 = n_ > 2 ? std::max(home[2] - ring, 0) : 0,
              hi2 = n_ > 2 ? std::min(home[2] + ring, cells_[2] - 1) : 0;
    for (c[2] = lo2; c[2] <= hi2; ++c[2])
      for (c[1] = lo1; c[1] <= hi1; ++c[1])
        for (c[0] = lo0; c[0] <= hi0; ++c[0]) {
          // Only the shell at Chebyshev distance `ring` (the inside was visited before).
          int chebyshev = std::abs(c[0] - home[0]);
          if (n_ > 1) chebyshev = std::max(chebyshev, std::abs(c[1] - home[1]));
          if (n_ > 2) chebyshev = std::max(chebyshev, std::abs(c[2] - home[2]));
          if (chebyshev == ring) visit_cell(c);
        }
    // Anything in ring + 1 or beyond is at least ring * cell - outside away.
    const double reach = ring * cell_ - outside;
    if (found == k && reach > 0.0 && reach * reach > d2_out[k - 1]) break;
  }
  return found;
}

BarrierWorkspace::BarrierWorkspace(int dimension, int agents, const BarrierFilterOptions& options)
    : grid(dimension, agents),
      rows(Eigen::MatrixXd::Zero(dimension, options.neighbours + 2 * dimension)),
      bounds(Eigen::VectorXd::Zero(options.neighbours + 2 * dimension)),
      relative(dimension),
      nominal(dimension),
      out(dimension),
      index(static_cast<std::size_t>(options.neighbours)),
      d2(static_cast<std::size_t>(options.neighbours)),
      infeasible(static_cast<std::size_t>(agents)) {}

}  // namespace dcoupling
