#include "dcoupling/localization/range_localizer.hpp"
#include "anchor_subset.hpp"
#include "dcoupling/core/shape_text.hpp"
#include "gauss_newton.hpp"

#include <Eigen/Cholesky>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>
#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/estimation/distance_coupled_estimator.hpp"

namespace dcoupling {
namespace {

using SmallMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 3, 3>;

}  // namespace

const char* to_string(LocateStatus status) {
  switch (status) {
    case LocateStatus::located: return "located";
    case LocateStatus::too_few_anchors: return "too_few_anchors";
    case LocateStatus::degenerate_anchors: return "degenerate_anchors";
  }
  return "unknown";
}

const char* to_string(RobustVerdict verdict) {
  switch (verdict) {
    case RobustVerdict::not_tested: return "not_tested";
    case RobustVerdict::consistent: return "consistent";
    case RobustVerdict::rejected: return "rejected";
    case RobustVerdict::unexplained: return "unexplained";
  }
  return "unknown";
}

const char* to_string(RefineStatus status) {
  switch (status) {
    case RefineStatus::not_run: return "not_run";
    case RefineStatus::converged: return "converged";
    case RefineStatus::max_iterations: return "max_iterations";
    case RefineStatus::failed: return "failed";
  }
  return "unknown";
}

void LocalizerOptions::validate(int anchor_count, int anchor_dimension) const {
  if (anchor_dimension != 2 && anchor_dimension != 3)
    throw InvalidInput("anchors", "2 or 3 coordinates per anchor", value_text(anchor_dimension));
  if (anchor_count < 1 || anchor_count > kMaxLocalizerAnchors)
    throw InvalidInput("anchors", "1 to " + value_text(kMaxLocalizerAnchors) + " anchors",
                       value_text(anchor_count));
  if (dimension != 0 && dimension != 2 && dimension != 3)
    throw InvalidInput("dimension", "2 or 3 (or 0 for the anchors' dimension)", value_text(dimension));
  if (dimension > anchor_dimension)
    throw InvalidInput("dimension", "at most the anchors' dimension " + value_text(anchor_dimension),
                       value_text(dimension));
  if (tag_height) {
    if (anchor_dimension != 3)
      throw InvalidInput("tag height", "3-D anchors (a height needs anchor heights)",
                         value_text(anchor_dimension) + "-D anchors");
    if (dimension == 3)
      throw InvalidInput("tag height", "dimension 2 (a known height fixes z)", "dimension 3");
    if (!std::isfinite(*tag_height))
      throw InvalidInput("tag height", "a finite number", value_text(*tag_height));
  }
  if (max_iterations < 1) throw InvalidInput("max iterations", ">= 1", value_text(max_iterations));
  if (!(step_tolerance > 0)) throw InvalidInput("step tolerance", "> 0", value_text(step_tolerance));
  if (!(min_flatness >= 0 && min_flatness < 1))
    throw InvalidInput("min flatness", "a number in [0, 1)", value_text(min_flatness));
  if (!(default_range_sigma > 0 && std::isfinite(default_range_sigma)))
    throw InvalidInput("range sigma", "a finite number > 0", value_text(default_range_sigma));
  if (!(robust_fit > 0 && robust_fit <= 1))
    throw InvalidInput("robust fit", "a fraction in (0, 1] of the robust threshold", value_text(robust_fit));
  if (!(robust_threshold > 0 && std::isfinite(robust_threshold)))
    throw InvalidInput("robust threshold", "a finite number > 0 (metres)", value_text(robust_threshold));
  if (!range_sigma.empty()) {
    if (static_cast<int>(range_sigma.size()) != anchor_count)
      throw InvalidInput("range sigma", "one per anchor (" + value_text(anchor_count) + ")",
                         value_text(range_sigma.size()));
    for (std::size_t i = 0; i < range_sigma.size(); ++i)
      if (!(range_sigma[i] > 0 && std::isfinite(range_sigma[i])))
        throw InvalidInput("range sigma", {i}, "a finite number > 0", value_text(range_sigma[i]));
  }
}

RangeLocalizer::RangeLocalizer(Eigen::MatrixXd anchors, LocalizerOptions options)
    : anchors_(std::move(anchors)), options_(std::move(options)) {
  options_.validate(static_cast<int>(anchors_.cols()), static_cast<int>(anchors_.rows()));
  if (!anchors_.allFinite()) throw InvalidInput("anchors", "finite coordinates", "a NaN or inf");
  solve_dimension_ = options_.dimension == 0 ? static_cast<int>(anchors_.rows()) : options_.dimension;
  solve_anchors_ = anchors_.topRows(solve_dimension_);
  height_offset_ = Eigen::VectorXd::Zero(anchors_.cols());
  if (options_.tag_height) height_offset_ = anchors_.row(2).transpose().array() - *options_.tag_height;
  weight_ = Eigen::VectorXd::Ones(anchors_.cols());
  variance_ =
      Eigen::VectorXd::Constant(anchors_.cols(), options_.default_range_sigma * options_.default_range_sigma);
  for (std::size_t i = 0; i < options_.range_sigma.size(); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    variance_[k] = options_.range_sigma[i] * options_.range_sigma[i];
    weight_[k] = 1.0 / variance_[k];
  }
  range_.assign(static_cast<std::size_t>(anchors_.cols()), 0.0);
  robust_anchors_.reserve(static_cast<std::size_t>(anchors_.cols()));

  geometry_ = analyze_anchor_geometry(solve_anchors_);
  if (is_degenerate(geometry_, options_.min_flatness))
    throw InvalidInput("anchors",
                       "anchors that span " + value_text(solve_dimension_) + "-D for a " +
                           value_text(solve_dimension_) + "-D solve",
                       explain_degeneracy(geometry_, options_.min_flatness));
  // Builds (and so checks: repeated anchors...) the full set's estimator up front. The geometry
  // passed, so a refusal is the estimator's: built again, it throws its own InvalidInput (which
  // anchors, why).
  const std::uint64_t all =
      anchors_.cols() == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << anchors_.cols()) - 1;
  const Subset& full = subset_for(all);
  if (!full.degenerate_reason.empty()) {
    const DistanceCoupledEstimator refused(solve_anchors_);
    throw InvalidInput("anchors", "anchors the estimator accepts", full.degenerate_reason);
  }
}

const RangeLocalizer::Subset& RangeLocalizer::subset_for(std::uint64_t mask) {
  const auto found = cache_.find(mask);
  if (found != cache_.end()) return found->second;
  Subset subset;
  for (int i = 0; i < anchor_count(); ++i)
    if (mask >> i & 1U) subset.anchors.push_back(i);
  detail::SubsetEstimator e =
      detail::subset_estimator(solve_anchors_, subset.anchors, mask, options_.min_flatness);
  subset.weights = std::move(e.weights);
  subset.offset = std::move(e.offset);
  subset.degenerate_reason = std::move(e.degenerate_reason);
  return cache_.emplace(mask, std::move(subset)).first->second;
}

std::uint64_t measured_anchor_mask(std::span<const RangeMeasurement> measurements, int anchor_count) {
  std::uint64_t mask = 0;
  for (std::size_t j = 0; j < measurements.size(); ++j) {
    const RangeMeasurement& m = measurements[j];
    if (m.anchor < 0 || m.anchor >= anchor_count)
      throw InvalidInput("measurements", std::vector<std::size_t>{j},
                         "an anchor index in [0, " + value_text(anchor_count - 1) + "]",
                         value_text(m.anchor));
    if (!(m.range >= 0) || !std::isfinite(m.range))
      throw InvalidInput("measurements", std::vector<std::size_t>{j},
                         "a finite range >= 0 for anchor " + value_text(m.anchor), value_text(m.range));
    const std::uint64_t bit = std::uint64_t{1} << m.anchor;
    if (mask & bit)
      throw InvalidInput("measurements", std::vector<std::size_t>{j}, "each anchor once",
                         "anchor " + value_text(m.anchor) + " again");
    mask |= bit;
  }
  return mask;
}

LocateResult RangeLocalizer::locate(std::span<const RangeMeasurement> measurements) {
  LocateResult result;
  std::uint64_t mask = measured_anchor_mask(measurements, anchor_count());
  for (const RangeMeasurement& m : measurements) {
    range_[static_cast<std::size_t>(m.anchor)] = m.range;
  }
  result.anchors_used = std::popcount(mask);
  result.used_mask = mask;
  result.linear = SolvedPosition::Constant(solve_dimension_, std::numeric_limits<double>::quiet_NaN());
  result.refined = result.linear;
  result.linear_covariance = PositionCovariance::Constant(solve_dimension_, solve_dimension_,
                                                          std::numeric_limits<double>::quiet_NaN());
  result.refined_covariance = result.linear_covariance;
  if (result.anchors_used < solve_dimension_ + 1) {
    result.status = LocateStatus::too_few_anchors;
    return result;
  }
  if (options_.robust && result.anchors_used >= solve_dimension_ + 2) {
    mask = reject_outliers(mask, result.rejected, result.robust);
    result.used_mask = mask;
    result.anchors_used = std::popcount(mask);
  }
  const Subset& subset = subset_for(mask);
  if (!subset.degenerate_reason.empty()) {
    result.status = LocateStatus::degenerate_anchors;
    result.reason = subset.degenerate_reason;
    return result;
  }
  for (int a : subset.anchors)
    if (range_[static_cast<std::size_t>(a)] < std::abs(height_offset_[a])) ++result.short_ranges;
  linear_estimate(subset, result.linear);
  linear_covariance(subset, result.linear_covariance);
  result.status = LocateStatus::located;
  result.refined = result.linear;
  result.refined_covariance = result.linear_covariance;
  const double linear_cost = weighted_cost(subset, result.linear);
  const double refined_cost = options_.refine ? refine(subset, linear_cost, result) : linear_cost;
  if (options_.refine && result.refine_status != RefineStatus::failed)
    if (!gauss_newton_covariance(subset, result.refined, result.refined_covariance))
      result.refined_covariance = result.linear_covariance;
  double total_weight = 0;
  for (int a : subset.anchors) total_weight += weight_[a];
  result.linear_rms_residual = std::sqrt(linear_cost / total_weight);
  result.refined_rms_residual = std::sqrt(refined_cost / total_weight);
  return result;
}

void RangeLocalizer::linear_estimate(const Subset& subset, SolvedPosition& x) const {
  // x = c + W s, s_j the squared (horizontal) range.
  x = subset.offset;
  for (std::size_t j = 0; j < subset.anchors.size(); ++j) {
    const int a = subset.anchors[j];
    const double r = range_[static_cast<std::size_t>(a)];
    const double dz = height_offset_[a];
    x += (r * r - dz * dz) * subset.weights.col(static_cast<Eigen::Index>(j));
  }
}

void RangeLocalizer::linear_covariance(const Subset& subset, PositionCovariance& cov) const {
  cov.setZero(solve_dimension_, solve_dimension_);
  for (std::size_t j = 0; j < subset.anchors.size(); ++j) {
    const int a = subset.anchors[j];
    const double r = range_[static_cast<std::size_t>(a)];
    const auto w = subset.weights.col(static_cast<Eigen::Index>(j));
    cov.noalias() += (4.0 * r * r * variance_[a]) * w * w.transpose();
  }
}

bool RangeLocalizer::gauss_newton_covariance(const Subset& subset, const SolvedPosition& x,
                                             PositionCovariance& cov) const {
  PositionCovariance information = PositionCovariance::Zero(solve_dimension_, solve_dimension_);
  for (int a : subset.anchors) {
    const double dz = height_offset_[a];
    const SolvedPosition diff = x - solve_anchors_.col(a);
    const double rho = std::sqrt(diff.squaredNorm() + dz * dz);
    if (!(rho > 1e-12)) continue;
    information.noalias() += (1.0 / (variance_[a] * rho * rho)) * diff * diff.transpose();
  }
  const Eigen::LDLT<PositionCovariance> ldlt(information);
  if (ldlt.info() != Eigen::Success ||
      !(ldlt.vectorD().minCoeff() > 1e-12 * std::max(1.0, ldlt.vectorD().maxCoeff())))
    return false;
  cov = ldlt.solve(PositionCovariance::Identity(solve_dimension_, solve_dimension_));
  return cov.allFinite();
}

// The robust test (LocalizerOptions::robust): a fit is consistent when every residual at its
// estimate is within robust_fit x robust_threshold. Nothing is rejected when the full fit is consistent;
// otherwise the smallest set of ranges (one, then two) whose removal leaves the lowest-cost
// consistent fit is rejected, when each of them misses that fit by more than robust_threshold.
// When no such set exists the ranges disagree in a way no small rejection explains, and all
// are kept: a rejection that cannot be justified is the one that hurts on clean data.
std::uint64_t RangeLocalizer::reject_outliers(std::uint64_t mask, int& rejected, RobustVerdict& verdict) {
  const double threshold = options_.robust_threshold;
  const double fit_bound = options_.robust_fit * threshold;
  SolvedPosition x(solve_dimension_);
  const auto residual = [&](int a, const SolvedPosition& at) {
    const double dz = height_offset_[a];
    return range_[static_cast<std::size_t>(a)] -
           std::sqrt((at - solve_anchors_.col(a)).squaredNorm() + dz * dz);
  };
  // The estimate of `subset` and whether every one of its ranges fits it.
  const auto consistent = [&](const Subset& subset, SolvedPosition& at) {
    linear_estimate(subset, at);
    for (int a : subset.anchors)
      if (!(std::abs(residual(a, at)) <= fit_bound)) return false;
    return true;
  };
  const Subset& all = subset_for(mask);
  if (!all.degenerate_reason.empty() || consistent(all, x)) {
    verdict = RobustVerdict::consistent;
    return mask;
  }
  const int k = std::popcount(mask);
  const int max_drop = std::min(2, k - solve_dimension_ - 1);
  std::vector<int>& present = robust_anchors_;
  present.assign(all.anchors.begin(), all.anchors.end());
  for (int drop = 1; drop <= max_drop; ++drop) {
    std::uint64_t best_mask = 0;
    double best_cost = std::numeric_limits<double>::infinity();
    SolvedPosition best_x(solve_dimension_);
    const auto consider = [&](std::uint64_t dropped) {
      const std::uint64_t candidate = mask & ~dropped;
      const Subset& without = subset_for(candidate);
      if (!without.degenerate_reason.empty() || !consistent(without, x)) return;
      for (int a : present)  // each dropped range must miss the consistent fit clearly
        if ((dropped >> a & 1U) && !(std::abs(residual(a, x)) > threshold)) return;
      const double cost = weighted_cost(without, x);
      if (cost < best_cost) best_cost = cost, best_mask = candidate, best_x = x;
    };
    for (std::size_t i = 0; i < present.size(); ++i) {
      const std::uint64_t first = std::uint64_t{1} << present[i];
      if (drop == 1) {
        consider(first);
        continue;
      }
      for (std::size_t j = i + 1; j < present.size(); ++j) consider(first | std::uint64_t{1} << present[j]);
    }
    if (best_mask != 0) {
      rejected = drop;
      verdict = RobustVerdict::rejected;
      return best_mask;
    }
  }
  verdict = RobustVerdict::unexplained;
  return mask;
}

double RangeLocalizer::weighted_cost(const Subset& subset, const SolvedPosition& x) const {
  double cost = 0;
  for (int a : subset.anchors) {
    const double dz = height_offset_[a];
    const double rho = std::sqrt((x - solve_anchors_.col(a)).squaredNorm() + dz * dz);
    const double e = range_[static_cast<std::size_t>(a)] - rho;
    cost += weight_[a] * e * e;
  }
  return cost;
}

double RangeLocalizer::refine(const Subset& subset, double linear_cost, LocateResult& result) const {
  SolvedPosition x = result.linear;
  double cost = linear_cost;
  result.refine_status = RefineStatus::max_iterations;
  if (!std::isfinite(cost)) {
    result.refine_status = RefineStatus::failed;
    return linear_cost;
  }
  // Normal equations of min sum w (r - rho)^2: (J^T W J) step = J^T W (r - rho), J = (x - a)^T / rho.
  const auto accumulate = [&](const SolvedPosition& at, detail::SmallMatrix& normal,
                              SolvedPosition& gradient) {
    for (int a : subset.anchors) {
      const double dz = height_offset_[a];
      const SolvedPosition diff = at - solve_anchors_.col(a);
      const double rho = std::sqrt(diff.squaredNorm() + dz * dz);
      if (!(rho > 1e-12)) continue;  // at the anchor: the range has no direction
      const SolvedPosition jac = diff / rho;
      normal.noalias() += weight_[a] * jac * jac.transpose();
      gradient += weight_[a] * (range_[static_cast<std::size_t>(a)] - rho) * jac;
    }
  };
  result.refine_status = detail::gauss_newton_with_halving(
      x, cost, options_.max_iterations, options_.step_tolerance, result.iterations, accumulate,
      [&](const SolvedPosition& trial) { return weighted_cost(subset, trial); });
  if (result.refine_status == RefineStatus::failed) return linear_cost;
  result.refined = x;
  return cost;
}

}  // namespace dcoupling
