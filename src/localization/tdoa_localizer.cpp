#include "dcoupling/localization/tdoa_localizer.hpp"
#include "anchor_subset.hpp"
#include "dcoupling/core/shape_text.hpp"
#include "gauss_newton.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "dcoupling/core/invalid_input.hpp"

namespace dcoupling {
namespace {

using SmallMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 3, 3>;

LocalizerOptions geometry_options(const TdoaOptions& o) {
  LocalizerOptions l;
  l.dimension = o.dimension;
  l.tag_height = o.tag_height;
  l.min_flatness = o.min_flatness;
  l.max_iterations = o.max_iterations;
  l.step_tolerance = o.step_tolerance;
  l.default_range_sigma = o.sigma;
  l.robust_threshold = o.robust_threshold;
  l.robust_fit = o.robust_fit;
  return l;
}

TdoaOptions starting_tdoa_fix_options(const TrackerOptions& o) {
  TdoaOptions t;
  t.dimension = o.dimension;
  t.tag_height = o.tag_height;
  t.min_flatness = o.min_flatness;
  t.sigma = o.range_sigma;
  t.robust = true;
  t.robust_threshold = o.robust_threshold;
  return t;
}

}  // namespace

const char* to_string(TdoaPairs pairs) { return pairs == TdoaPairs::star ? "star" : "chain"; }

std::uint64_t tdoa_anchor_mask(std::span<const TdoaMeasurement> measurements, int anchor_count) {
  std::uint64_t mask = 0;
  for (std::size_t j = 0; j < measurements.size(); ++j) {
    const TdoaMeasurement& m = measurements[j];
    for (int a : {m.anchor_a, m.anchor_b})
      if (a < 0 || a >= anchor_count)
        throw InvalidInput("measurements", std::vector<std::size_t>{j},
                           "anchor indices in [0, " + value_text(anchor_count - 1) + "]", value_text(a));
    if (m.anchor_a == m.anchor_b)
      throw InvalidInput("measurements", std::vector<std::size_t>{j}, "two different anchors in a difference",
                         "anchor " + value_text(m.anchor_a) + " twice");
    if (!std::isfinite(m.tdoa))
      throw InvalidInput(
          "measurements", std::vector<std::size_t>{j},
          "a finite difference for anchors " + value_text(m.anchor_a) + ", " + value_text(m.anchor_b),
          value_text(m.tdoa));
    for (std::size_t i = 0; i < j; ++i) {
      const TdoaMeasurement& o = measurements[i];
      if ((o.anchor_a == m.anchor_a && o.anchor_b == m.anchor_b) ||
          (o.anchor_a == m.anchor_b && o.anchor_b == m.anchor_a))
        throw InvalidInput("measurements", {i, j}, "each anchor pair once",
                           "anchors " + value_text(m.anchor_a) + ", " + value_text(m.anchor_b) + " twice");
    }
    mask |= std::uint64_t{1} << m.anchor_a | std::uint64_t{1} << m.anchor_b;
  }
  return mask;
}

void TdoaOptions::validate(int anchor_count, int anchor_dimension) const {
  geometry_options(*this).validate(anchor_count, anchor_dimension);
}

TdoaLocalizer::TdoaLocalizer(Eigen::MatrixXd anchors, TdoaOptions options)
    : anchors_(std::move(anchors)), options_(std::move(options)) {
  options_.validate(static_cast<int>(anchors_.cols()), static_cast<int>(anchors_.rows()));
  // The anchors' own checks (finite, not degenerate in the solved coordinates) are the range
  // localizer's; the probe is dropped.
  const RangeLocalizer probe(anchors_, geometry_options(options_));
  solve_dimension_ = probe.solve_dimension();
  solve_anchors_ = anchors_.topRows(solve_dimension_);
  height_offset_ = Eigen::VectorXd::Zero(anchors_.cols());
  if (options_.tag_height) height_offset_ = anchors_.row(2).transpose().array() - *options_.tag_height;
  too_few_reason_ = "a " + value_text(solve_dimension_) + "-D TDoA fix needs at least " +
                    value_text(solve_dimension_ + 2) + " anchors connected by differences";
  const auto p = static_cast<std::size_t>(anchors_.cols());
  component_.reserve(p);
  order_.reserve(p);
  potential_.assign(p, 0.0);
}

const TdoaLocalizer::Subset& TdoaLocalizer::subset_for(std::uint64_t mask) {
  const auto found = cache_.find(mask);
  if (found != cache_.end()) return found->second;
  std::vector<int> members;
  for (int i = 0; i < anchor_count(); ++i)
    if (mask >> i & 1U) members.push_back(i);
  detail::SubsetEstimator e = detail::subset_estimator(solve_anchors_, members, mask, options_.min_flatness);
  return cache_
      .emplace(mask, Subset{std::move(e.weights), std::move(e.offset), std::move(e.degenerate_reason)})
      .first->second;
}

double TdoaLocalizer::predicted(const TdoaMeasurement& m, const SolvedPosition& p) const {
  const double za = height_offset_[m.anchor_a], zb = height_offset_[m.anchor_b];
  return std::sqrt((p - solve_anchors_.col(m.anchor_b)).squaredNorm() + zb * zb) -
         std::sqrt((p - solve_anchors_.col(m.anchor_a)).squaredNorm() + za * za);
}

bool TdoaLocalizer::gradient(const TdoaMeasurement& m, const SolvedPosition& p, SolvedPosition& u,
                             double& h) const {
  const double za = height_offset_[m.anchor_a], zb = height_offset_[m.anchor_b];
  const auto a = solve_anchors_.col(m.anchor_a), b = solve_anchors_.col(m.anchor_b);
  const double ra = std::sqrt((p - a).squaredNorm() + za * za),
               rb = std::sqrt((p - b).squaredNorm() + zb * zb);
  h = rb - ra;
  if (!(ra > 1e-9) || !(rb > 1e-9)) return false;
  u = (p - b) / rb - (p - a) / ra;
  return true;
}

double TdoaLocalizer::cost(std::span<const TdoaMeasurement> measurements, const SolvedPosition& x) const {
  double c = 0;
  for (std::size_t j = 0; j < measurements.size(); ++j) {
    if (!active_[j]) continue;
    const double e = measurements[j].tdoa - predicted(measurements[j], x);
    c += e * e;
  }
  return c;
}

// 1. The largest connected set of anchors in the pair graph (union-find over <= 64 anchors).
std::uint64_t TdoaLocalizer::largest_connected_anchors(std::span<const TdoaMeasurement> measurements,
                                                       TdoaFix& fix) {
  const int p = anchor_count();
  component_.assign(static_cast<std::size_t>(p), -1);
  for (int a = 0; a < p; ++a) component_[static_cast<std::size_t>(a)] = a;
  const auto root = [&](int a) {
    while (component_[static_cast<std::size_t>(a)] != a) a = component_[static_cast<std::size_t>(a)];
    return a;
  };
  std::uint64_t present = 0;
  for (std::size_t j = 0; j < measurements.size(); ++j) {
    if (!active_[j]) continue;
    const int ra = root(measurements[j].anchor_a), rb = root(measurements[j].anchor_b);
    component_[static_cast<std::size_t>(std::max(ra, rb))] = std::min(ra, rb);
    present |= std::uint64_t{1} << measurements[j].anchor_a | std::uint64_t{1} << measurements[j].anchor_b;
  }
  fix.used_mask = present;
  fix.anchors = std::popcount(present);
  std::uint64_t best = 0;
  for (int a = 0; a < p; ++a) {
    if (!(present >> a & 1U) || root(a) != a) continue;
    std::uint64_t members = 0;
    for (int b = 0; b < p; ++b)
      if ((present >> b & 1U) && root(b) == a) members |= std::uint64_t{1} << b;
    if (std::popcount(members) > std::popcount(best)) best = members;
  }
  return best;
}

// 2. Potentials phi_i = d_i - d_r: least squares over the pairs inside the set, phi_r = 0,
// r the anchor with most pairs (the graph Laplacian with r's row and column removed).
Eigen::Index TdoaLocalizer::potentials(std::span<const TdoaMeasurement> measurements, std::uint64_t set,
                                       Eigen::VectorXd& phi) {
  const int p = anchor_count();
  const std::uint64_t best = set;
  order_.clear();
  for (int a = 0; a < p; ++a)
    if (best >> a & 1U) order_.push_back(a);
  const auto k = static_cast<Eigen::Index>(order_.size());
  std::vector<int>& local = component_;  // anchor -> index in order_ (the roots are no longer needed)
  for (Eigen::Index i = 0; i < k; ++i)
    local[static_cast<std::size_t>(order_[static_cast<std::size_t>(i)])] = static_cast<int>(i);
  Eigen::MatrixXd laplacian = Eigen::MatrixXd::Zero(k, k);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(k);
  for (std::size_t j = 0; j < measurements.size(); ++j) {
    const TdoaMeasurement& m = measurements[j];
    if (!active_[j] || !(best >> m.anchor_a & 1U)) continue;
    const int ia = local[static_cast<std::size_t>(m.anchor_a)],
              ib = local[static_cast<std::size_t>(m.anchor_b)];
    laplacian(ia, ia) += 1;
    laplacian(ib, ib) += 1;
    laplacian(ia, ib) -= 1;
    laplacian(ib, ia) -= 1;
    rhs[ib] += m.tdoa;  // phi_b - phi_a = m
    rhs[ia] -= m.tdoa;
  }
  Eigen::Index r = 0;
  for (Eigen::Index i = 1; i < k; ++i)
    if (laplacian(i, i) > laplacian(r, r)) r = i;
  // Reduced system without r (phi_r = 0): swap r to the end and solve the leading block.
  phi = Eigen::VectorXd::Zero(k);
  Eigen::PermutationMatrix<Eigen::Dynamic> perm(k);
  perm.setIdentity();
  perm.indices()[r] = static_cast<int>(k - 1);
  perm.indices()[k - 1] = static_cast<int>(r);
  const Eigen::MatrixXd permuted = perm * laplacian * perm.transpose();
  const Eigen::VectorXd prhs = perm * rhs;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(permuted.topLeftCorner(k - 1, k - 1));
  Eigen::VectorXd reduced = Eigen::VectorXd::Zero(k);
  reduced.head(k - 1) = ldlt.solve(prhs.head(k - 1));
  phi = perm.transpose() * reduced;
  return r;
}

// 3. x(d_r) = x0 + d_r g (W 1 = 0 removes d_r^2), then |x(d_r) - a_r|^2 + dz_r^2 = d_r^2: the
// root of lower cost is the linear estimate (fix.linear, fix.reference_range). Returns its cost.
double TdoaLocalizer::linear_estimate(std::span<const TdoaMeasurement> measurements, const Subset& subset,
                                      const Eigen::VectorXd& phi, Eigen::Index r, TdoaFix& fix) const {
  const int n = solve_dimension_;
  const auto k = static_cast<Eigen::Index>(order_.size());
  const int ref = order_[static_cast<std::size_t>(r)];
  SolvedPosition x0 = subset.offset, g = SolvedPosition::Zero(n);
  for (Eigen::Index i = 0; i < k; ++i) {
    const double dz = height_offset_[order_[static_cast<std::size_t>(i)]];
    x0 += (phi[i] * phi[i] - dz * dz) * subset.weights.col(i);
    g += 2.0 * phi[i] * subset.weights.col(i);
  }
  const SolvedPosition offset = x0 - solve_anchors_.col(ref);
  const double dz_r = height_offset_[ref];
  const double qa = g.squaredNorm() - 1.0, qb = 2.0 * offset.dot(g), qc = offset.squaredNorm() + dz_r * dz_r;
  double roots[2] = {-1.0, -1.0};
  if (std::abs(qa) < 1e-12) {
    if (qb != 0) roots[0] = -qc / qb;
  } else {
    const double disc = qb * qb - 4 * qa * qc;
    if (disc >= 0) {
      // The numerically stable pair of roots.
      const double s = -0.5 * (qb + std::copysign(std::sqrt(disc), qb));
      roots[0] = s / qa;
      roots[1] = s != 0 ? qc / s : -1.0;
    } else {
      roots[0] = std::max(0.0, -qb / (2 * qa));  // the closest approach under noise
    }
  }
  double best_cost = std::numeric_limits<double>::infinity();
  SolvedPosition candidate(n);
  for (double dr : roots) {
    if (!(dr >= 0) || !std::isfinite(dr)) continue;
    candidate = x0 + dr * g;
    const double c = cost(measurements, candidate);
    if (c < best_cost) best_cost = c, fix.linear = candidate, fix.reference_range = dr;
  }
  if (!std::isfinite(best_cost)) {  // no non-negative root: start from d_r = 0
    fix.linear = x0;
    fix.reference_range = 0;
    best_cost = cost(measurements, fix.linear);
  }
  fix.reference_anchor = ref;
  return best_cost;
}

// The Gauss-Newton normal matrix and gradient of m - (d_b - d_a) at `at` (u: workspace).
void TdoaLocalizer::accumulate_normal(std::span<const TdoaMeasurement> measurements, const SolvedPosition& at,
                                      PositionCovariance& normal, SolvedPosition& gradient,
                                      SolvedPosition& u) const {
  for (std::size_t j = 0; j < measurements.size(); ++j) {
    if (!active_[j]) continue;
    const TdoaMeasurement& m = measurements[j];
    const double za = height_offset_[m.anchor_a], zb = height_offset_[m.anchor_b];
    const SolvedPosition db = at - solve_anchors_.col(m.anchor_b), da = at - solve_anchors_.col(m.anchor_a);
    const double rb = std::sqrt(db.squaredNorm() + zb * zb), ra = std::sqrt(da.squaredNorm() + za * za);
    if (!(rb > 1e-12) || !(ra > 1e-12)) continue;  // at an anchor: no direction
    u = db / rb - da / ra;
    normal.noalias() += u * u.transpose();
    gradient += (m.tdoa - (rb - ra)) * u;
  }
}

// 4. Gauss-Newton on m - (d_b - d_a) from the linear estimate (cost c), step halving; then the
// covariance at the fix: a singular information matrix means the differences do not
// determine the position (e.g. every anchor on one hyperbola's axis).
bool TdoaLocalizer::refine(std::span<const TdoaMeasurement> measurements, double c, TdoaFix& fix) const {
  const int n = solve_dimension_;
  SolvedPosition x = fix.linear;
  SolvedPosition u(n);
  fix.refine_status = RefineStatus::max_iterations;
  fix.iterations = 0;
  const auto accumulate = [&](const SolvedPosition& at, detail::SmallMatrix& normal,
                              SolvedPosition& gradient) {
    accumulate_normal(measurements, at, normal, gradient, u);
  };
  if (std::isfinite(c))
    fix.refine_status = detail::gauss_newton_with_halving(
        x, c, options_.max_iterations, options_.step_tolerance, fix.iterations, accumulate,
        [&](const SolvedPosition& trial) { return cost(measurements, trial); });
  fix.refined = x;
  SmallMatrix normal = SmallMatrix::Zero(n, n);
  SolvedPosition gradient = SolvedPosition::Zero(n);
  accumulate(x, normal, gradient);
  const Eigen::LDLT<SmallMatrix> information(normal);
  if (!x.allFinite() || detail::singular(information)) {
    fix.status = LocateStatus::degenerate_anchors;
    fix.reason = "the differences do not determine the position (singular Gauss-Newton normal matrix)";
    return false;
  }
  fix.covariance = (options_.sigma * options_.sigma) * information.solve(SmallMatrix::Identity(n, n));
  int used = 0;
  for (std::size_t j = 0; j < measurements.size(); ++j) used += active_[j] ? 1 : 0;
  fix.used = used;
  fix.rms_residual = std::sqrt(c / std::max(1, used));
  fix.status = LocateStatus::located;
  return true;
}

bool TdoaLocalizer::fit(std::span<const TdoaMeasurement> measurements, TdoaFix& fix) {
  const int n = solve_dimension_;
  const std::uint64_t best = largest_connected_anchors(measurements, fix);
  if (std::popcount(best) < n + 2) {
    fix.status = LocateStatus::too_few_anchors;
    fix.reason = too_few_reason_;
    return false;
  }
  const Subset& subset = subset_for(best);
  if (!subset.degenerate_reason.empty()) {
    fix.status = LocateStatus::degenerate_anchors;
    fix.reason = subset.degenerate_reason;
    return false;
  }
  Eigen::VectorXd phi;
  const Eigen::Index r = potentials(measurements, best, phi);
  return refine(measurements, linear_estimate(measurements, subset, phi, r, fix), fix);
}

TdoaFix TdoaLocalizer::locate(std::span<const TdoaMeasurement> measurements) {
  tdoa_anchor_mask(measurements, anchor_count());  // the contract
  TdoaFix fix;
  const int n = solve_dimension_;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  fix.linear = fix.refined = SolvedPosition::Constant(n, nan);
  fix.covariance = PositionCovariance::Constant(n, n, nan);
  active_.assign(measurements.size(), 1);
  if (!fit(measurements, fix)) return fix;
  const int m = static_cast<int>(measurements.size());
  if (!options_.robust || m < n + 2) return fix;
  // The robust test (the file comment): at the fix, then leaving each difference out.
  const double threshold = options_.robust_threshold, fit_bound = options_.robust_fit * threshold;
  const auto consistent = [&](const TdoaFix& f) {
    for (std::size_t j = 0; j < measurements.size(); ++j)
      if (active_[j] &&
          !(std::abs(measurements[j].tdoa - predicted(measurements[j], f.refined)) <= fit_bound))
        return false;
    return true;
  };
  if (consistent(fix)) {
    fix.robust = RobustVerdict::consistent;
    return fix;
  }
  TdoaFix best;
  double best_cost = std::numeric_limits<double>::infinity();
  int best_index = -1;
  for (std::size_t j = 0; j < measurements.size(); ++j) {
    active_.assign(measurements.size(), 1);
    active_[j] = 0;
    TdoaFix without;
    if (!fit(measurements, without) || !consistent(without)) continue;
    if (!(std::abs(measurements[j].tdoa - predicted(measurements[j], without.refined)) > threshold)) continue;
    const double c = cost(measurements, without.refined);
    if (c < best_cost) best_cost = c, best = without, best_index = static_cast<int>(j);
  }
  if (best_index < 0) {
    fix.robust = RobustVerdict::unexplained;
    return fix;
  }
  best.robust = RobustVerdict::rejected;
  best.rejected = 1;
  best.rejected_index = best_index;
  return best;
}

TdoaTracker::TdoaTracker(Eigen::MatrixXd anchors, TrackerOptions options)
    : options_(std::move(options)), localizer_(anchors, starting_tdoa_fix_options(options_)) {
  options_.validate(static_cast<int>(anchors.cols()), static_cast<int>(anchors.rows()));
  order_.reserve(16);
}

void TdoaTracker::start(TrackState& state, double t, TrackStep& step) const {
  start_track(state, t, fix_.refined, fix_.covariance, options_.initial_speed_sigma, fix_.used, fix_.rejected,
              step);
}

TrackStep TdoaTracker::update(TrackState& state, double t, std::span<const TdoaMeasurement> measurements) {
  TrackStep step;
  step.t = t;
  const int n = solve_dimension();
  if (!state.started) {
    fix_ = localizer_.locate(measurements);  // also checks the contract
    if (fix_.status != LocateStatus::located) {
      step.status = TrackStatus::waiting;
      step.locate_status = fix_.status;
      return step;
    }
    start(state, t, step);
    step.status = TrackStatus::started;
    return step;
  }
  tdoa_anchor_mask(measurements, localizer_.anchor_count());
  const double dt = std::max(0.0, t - state.t);
  predict_constant_velocity(state, dt, options_.process_noise);
  step.dt = dt;
  step.predicted = state.x;
  step.predicted_cov = state.P;
  TrackVector& x = state.x;
  TrackMatrix& P = state.P;
  const double variance = options_.range_sigma * options_.range_sigma;
  const double gate2 = options_.gate * options_.gate;
  SolvedPosition u(n), p(n);
  TrackVector ph(2 * n);
  const auto linearize = [&](std::size_t i, double& h) {
    p = x.head(n);
    return localizer_.gradient(measurements[i], p, u, h);
  };
  sequential_gated_updates(
      state, measurements.size(), linearize, [&](std::size_t i) { return measurements[i].tdoa; }, u, variance,
      gate2, ph, order_, step);
  state.t = std::max(state.t, t);
  step.status = TrackStatus::updated;
  if (lost_track(state, step, n + 1, options_.restart_after)) {
    fix_ = localizer_.locate(measurements);
    if (fix_.status == LocateStatus::located) {
      start(state, t, step);
      step.status = TrackStatus::restarted;
      return step;
    }
  }
  step.filtered = x;
  step.filtered_cov = P;
  return step;
}

}  // namespace dcoupling
