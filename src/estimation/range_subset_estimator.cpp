#include "dcoupling/estimation/range_subset_estimator.hpp"

#include <cmath>
#include <stdexcept>

#include "dcoupling/core/argument_checks.hpp"

namespace dcoupling {
namespace {

// The pair set over the anchors of `mask`, renumbered 0.. in order; false when no pair survives.
bool restricted_pairs(const DistanceCoupledEstimator& full, unsigned mask,
                      const std::vector<int>& index_in_subset, PairSet& out) {
  const PairSet& set = full.pair_set();
  switch (set.kind) {
    case PairSet::Kind::all: out = PairSet::all_pairs(); return true;
    case PairSet::Kind::reference:
      if (!(mask >> set.reference_anchor & 1u)) return false;
      out = PairSet::reference_to(index_in_subset[static_cast<std::size_t>(set.reference_anchor)]);
      return true;
    case PairSet::Kind::explicit_list: {
      std::vector<std::pair<int, int>> kept;
      for (const auto& [i, j] : full.pairs())
        if ((mask >> i & 1u) && (mask >> j & 1u))
          kept.emplace_back(index_in_subset[static_cast<std::size_t>(i)],
                            index_in_subset[static_cast<std::size_t>(j)]);
      if (kept.empty()) return false;
      out = PairSet::from_list(std::move(kept));
      return true;
    }
  }
  return false;
}

// In-place Cholesky of the n x n SPD matrix G (lower triangle), then G z = rhs into z.
// False when a pivot falls below 1e-12 of the trace: the arrived anchors do not span n-D.
bool cholesky_solve(Eigen::MatrixXd& G, const Eigen::VectorXd& rhs, Eigen::VectorXd& z) noexcept {
  const Eigen::Index n = G.rows();
  const double trace = G.trace();
  if (!(trace > 0.0) || !std::isfinite(trace)) return false;
  for (Eigen::Index j = 0; j < n; ++j) {
    double pivot = G(j, j);
    for (Eigen::Index k = 0; k < j; ++k) pivot -= G(j, k) * G(j, k);
    if (!(pivot > 1e-12 * trace)) return false;
    G(j, j) = std::sqrt(pivot);
    for (Eigen::Index i = j + 1; i < n; ++i) {
      double v = G(i, j);
      for (Eigen::Index k = 0; k < j; ++k) v -= G(i, k) * G(j, k);
      G(i, j) = v / G(j, j);
    }
  }
  for (Eigen::Index i = 0; i < n; ++i) {  // L w = rhs
    double v = rhs[i];
    for (Eigen::Index k = 0; k < i; ++k) v -= G(i, k) * z[k];
    z[i] = v / G(i, i);
  }
  for (Eigen::Index i = n - 1; i >= 0; --i) {  // L^T z = w
    double v = z[i];
    for (Eigen::Index k = i + 1; k < n; ++k) v -= G(k, i) * z[k];
    z[i] = v / G(i, i);
  }
  return true;
}

// gram = Y Y^T minus y_i y_i^T and sum = sum of y_i over the missing i; fixed size for the
// planar and spatial cases (the loop runs once per lost range, about p q times a step).
template <int N>
void downdate(const Eigen::MatrixXd& scatter, const Eigen::MatrixXd& centred, std::span<const int> missing,
              Eigen::MatrixXd& gram, Eigen::VectorXd& sum) noexcept {
  if constexpr (N == Eigen::Dynamic) {  // in the workspace's buffers: no temporary
    gram = scatter;
    sum.setZero();
    for (const int i : missing) {
      sum += centred.col(i);
      gram.noalias() -= centred.col(i) * centred.col(i).transpose();
    }
  } else {
    Eigen::Matrix<double, N, N> g = scatter;
    Eigen::Matrix<double, N, 1> s = Eigen::Matrix<double, N, 1>::Zero();
    for (const int i : missing) {
      const Eigen::Matrix<double, N, 1> y = centred.col(i);
      s += y;
      g.noalias() -= y * y.transpose();
    }
    gram = g;
    sum = s;
  }
}

}  // namespace

RangeSubsetWorkspace::RangeSubsetWorkspace(int dimension, int anchor_count)
    : gram(dimension, dimension),
      sum(dimension),
      rhs(dimension),
      g(anchor_count),
      sums(dimension + 1),
      missing(static_cast<std::size_t>(anchor_count)),
      lost(static_cast<std::size_t>(anchor_count), 0) {}

RangeSubsetEstimator::RangeSubsetEstimator(const DistanceCoupledEstimator& full) : full_(full) {
  const int n = full_.dimension(), p = full_.anchor_count();
  const Eigen::MatrixXd& anchors = full_.anchors();
  centroid_ = anchors.rowwise().mean();
  centred_ = anchors.colwise() - centroid_;
  centred_and_ones_.resize(p, n + 1);
  centred_and_ones_.leftCols(n) = centred_.transpose();
  centred_and_ones_.col(n).setOnes();
  centred_squared_ = centred_.colwise().squaredNorm().transpose();
  centred_weighted_norms_ = centred_ * centred_squared_;
  centred_squared_sum_ = centred_squared_.sum();
  scatter_ = centred_ * centred_.transpose();
  if (full_.pair_set().kind != PairSet::Kind::all) pairs_ = full_.pairs();
  if (p > kMaxCachedAnchors) return;

  const unsigned masks = 1u << p;
  table_valid_.assign(masks, 0);
  table_weights_ = Eigen::MatrixXd::Zero(p, static_cast<Eigen::Index>(n) * masks);
  table_offsets_ = Eigen::MatrixXd::Zero(n, masks);
  std::vector<int> index_in_subset(static_cast<std::size_t>(p), -1);
  for (unsigned mask = 1; mask < masks; ++mask) {
    std::vector<int> members;
    for (int i = 0; i < p; ++i)
      if (mask >> i & 1u) {
        index_in_subset[static_cast<std::size_t>(i)] = static_cast<int>(members.size());
        members.push_back(i);
      }
    if (static_cast<int>(members.size()) < n + 1) continue;
    PairSet pairs;
    if (!restricted_pairs(full_, mask, index_in_subset, pairs)) continue;
    Eigen::MatrixXd subset(n, static_cast<Eigen::Index>(members.size()));
    for (std::size_t s = 0; s < members.size(); ++s)
      subset.col(static_cast<Eigen::Index>(s)) = anchors.col(members[s]);
    try {
      const DistanceCoupledEstimator estimator(std::move(subset), std::move(pairs));
      auto block = table_weights_.middleCols(static_cast<Eigen::Index>(n) * mask, n);
      for (std::size_t s = 0; s < members.size(); ++s)
        block.row(members[s]) =
            estimator.squared_distance_weights().col(static_cast<Eigen::Index>(s)).transpose();
      table_offsets_.col(mask) = estimator.offset();
      table_valid_[mask] = 1;
    } catch (const std::invalid_argument&) {
      // The arrived anchors do not span n-D (or the surviving pairs do not): no estimate.
    }
  }
}

bool RangeSubsetEstimator::estimate(const Eigen::Ref<const Eigen::VectorXd>& distances,
                                    RangeSubsetWorkspace& ws,
                                    Eigen::Ref<Eigen::VectorXd> position_out) const noexcept {
  DCOUPLING_CHECK_ARGUMENT_SIZE(distances.size(), anchor_count());
  // The missing indices without a branch (dropouts are random: a branch would mispredict).
  const Eigen::Index p = anchor_count();
  std::size_t missing = 0;
  int* const missing_out = ws.missing.data();
  for (Eigen::Index i = 0; i < p; ++i) {
    missing_out[missing] = static_cast<int>(i);
    missing += std::isnan(distances[i]);
  }
  return estimate(distances, std::span<const int>(missing_out, missing), ws, position_out);
}

bool RangeSubsetEstimator::estimate(const Eigen::Ref<const Eigen::VectorXd>& distances,
                                    std::span<const int> missing, RangeSubsetWorkspace& ws,
                                    Eigen::Ref<Eigen::VectorXd> position_out) const noexcept {
  DCOUPLING_CHECK_ARGUMENT_SIZE(distances.size(), anchor_count());
  DCOUPLING_CHECK_ARGUMENT_SIZE(position_out.size(), dimension());
  if (missing.empty()) {
    full_.estimate(distances, position_out);
    return true;
  }
  if (!cached()) return estimate_downdated(distances, missing, ws, position_out);
  const int p = anchor_count(), n = dimension();
  unsigned mask = (1u << p) - 1u;
  for (const int i : missing) mask &= ~(1u << i);
  if (!table_valid_[mask]) return false;
  const auto weights = table_weights_.middleCols(static_cast<Eigen::Index>(n) * mask, n);
  for (int j = 0; j < n; ++j) {
    double x = table_offsets_(j, mask);
    for (int i = 0; i < p; ++i)
      if (mask >> i & 1u) x += weights(i, j) * (distances[i] * distances[i]);
    position_out[j] = x;
  }
  return true;
}

bool RangeSubsetEstimator::estimate_downdated(const Eigen::Ref<const Eigen::VectorXd>& distances,
                                              std::span<const int> missing, RangeSubsetWorkspace& ws,
                                              Eigen::Ref<Eigen::VectorXd> position_out) const noexcept {
  const Eigen::Index p = anchor_count();
  const int n = dimension();
  const double arrived = static_cast<double>(p - static_cast<Eigen::Index>(missing.size()));
  if (arrived < n + 1) return false;
  const double* const d = distances.data();
  const double* const squared = centred_squared_.data();  // raw pointers: the workspace may alias nothing

  if (pairs_.empty()) {
    // All pairs: S_S and sum_S (y_i - ȳ_S) g_i from the full sums minus the missing terms.
    // s = sum of the missing y_i, so sum_S y_i = -s and ȳ_S = -s / |S|.
    if (n == 2)
      downdate<2>(scatter_, centred_, missing, ws.gram, ws.sum);
    else if (n == 3)
      downdate<3>(scatter_, centred_, missing, ws.gram, ws.sum);
    else
      downdate<Eigen::Dynamic>(scatter_, centred_, missing, ws.gram, ws.sum);
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b) ws.gram(a, b) -= ws.sum[a] * ws.sum[b] / arrived;
    bool finite = true;
    for (const int i : missing) finite = finite && std::isfinite(d[i]);
    if (finite) {
      // The lost entries hold numbers: sum over every range, like the full estimate (one
      // contiguous dot product of d^2 per coordinate), then take the lost ranges' terms out.
      // sum_i y_i g_i = Y d^2 - sum_i y_i |y_i|^2 and sum_i g_i = |d|^2 - sum_i |y_i|^2.
      const auto d2 = distances.array().square().matrix();
      for (int a = 0; a < n; ++a) ws.sums[a] = centred_and_ones_.col(a).dot(d2) - centred_weighted_norms_[a];
      ws.sums[n] = distances.squaredNorm() - centred_squared_sum_;
      for (const int i : missing) {
        const double gi = d[i] * d[i] - squared[i];
        for (int a = 0; a < n; ++a) ws.sums[a] -= centred_(a, i) * gi;
        ws.sums[n] -= gi;
      }
    } else {
      // NaN where lost: g_i = d_i^2 - |y_i|^2 in one vectorisable pass, 0 where lost, then
      // sum_S y_i g_i and sum_S g_i together in one pass over g ([Y^T 1] column-major).
      double* const g = ws.g.data();
      for (Eigen::Index i = 0; i < p; ++i) g[i] = d[i] * d[i] - squared[i];
      for (const int i : missing) g[i] = 0.0;
      ws.sums.noalias() = centred_and_ones_.transpose() * ws.g;
    }
    const double g_mean = ws.sums[n] / arrived;
    for (int a = 0; a < n; ++a) ws.rhs[a] = ws.sums[a] + g_mean * ws.sum[a];
  } else {
    // Any other pair set: the surviving pair rows b_r = y_i - y_j, G = sum b b^T, rhs = sum b (g_i - g_j).
    for (const int i : missing) ws.lost[static_cast<std::size_t>(i)] = 1;
    ws.gram.setZero();
    ws.rhs.setZero();
    for (const auto& [i, j] : pairs_) {
      if (ws.lost[static_cast<std::size_t>(i)] || ws.lost[static_cast<std::size_t>(j)])
        continue;  // the pair lost a range
      ws.sum = centred_.col(i) - centred_.col(j);
      ws.gram.noalias() += ws.sum * ws.sum.transpose();
      ws.rhs += ((d[i] * d[i] - squared[i]) - (d[j] * d[j] - squared[j])) * ws.sum;
    }
    for (const int i : missing) ws.lost[static_cast<std::size_t>(i)] = 0;
  }
  // ws.sum is free again: it takes the solution z = S_S^{-1} rhs.
  if (!cholesky_solve(ws.gram, ws.rhs, ws.sum)) return false;
  position_out = centroid_ - 0.5 * ws.sum;
  return true;
}

}  // namespace dcoupling
