// Joint anchors + tag path by robust nonlinear least squares: the survey's steps (checks,
// solves from the starts of anchor_survey_starts.cpp, refixes, statistics, covariance,
// alignment) around its own Levenberg-Marquardt (SurveySolver::schur, anchor_survey_schur.cpp),
// or Ceres' through anchor_survey_ceres.cpp when built with it. Neither this file nor the
// public header sees Ceres.
#include "dcoupling/localization/anchor_survey.hpp"
#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "anchor_survey_solve.hpp"

#include "dcoupling/geometry/kabsch.hpp"
#include "dcoupling/localization/anchor_geometry.hpp"
#include "dcoupling/localization/range_localizer.hpp"

namespace dcoupling {
namespace {

using detail::SurveyContext;
using detail::SurveyLayout;
using detail::SurveyStart;

/// The problem's own checks (the options have theirs): dimension, counts, prior, heights,
/// every range's indices and value.
void validate_survey_problem(const SurveyProblem& problem) {
  const int d = problem.dimension;
  const int p = problem.anchor_count;
  const int m = problem.position_count;
  if (d != 2 && d != 3) throw InvalidInput("dimension", "2 or 3", value_text(d));
  if (p < d + 1)
    throw InvalidInput("anchors", "at least " + value_text(d + 1) + " for a " + value_text(d) + "-D survey",
                       value_text(p));
  if (p > kMaxLocalizerAnchors)
    throw InvalidInput("anchors", "at most " + value_text(kMaxLocalizerAnchors), value_text(p));
  if (m < 0) throw InvalidInput("positions", "a count >= 0", value_text(m));
  if (problem.prior &&
      (problem.prior->rows() != d || problem.prior->cols() != p || !problem.prior->allFinite()))
    throw InvalidInput("prior", value_text(d) + " x " + value_text(p) + " finite coordinates",
                       value_text(problem.prior->rows()) + " x " + value_text(problem.prior->cols()));
  const double dz = d == 2 ? problem.anchor_height - problem.tag_height : 0.0;
  if (!std::isfinite(dz)) throw InvalidInput("heights", "finite numbers");
  for (std::size_t i = 0; i < problem.ranges.size(); ++i) {
    const SurveyRange& r = problem.ranges[i];
    if (r.anchor < 0 || r.anchor >= p || r.position < 0 || r.position >= m)
      throw InvalidInput("ranges", {i},
                         "anchor in [0, " + value_text(p) + ") and position in [0, " + value_text(m) + ")",
                         value_text(r.anchor) + ", " + value_text(r.position));
    if (!(r.range >= 0) || !std::isfinite(r.range))
      throw InvalidInput("ranges", {i}, "a finite range >= 0", value_text(r.range));
  }
  for (std::size_t i = 0; i < problem.anchor_ranges.size(); ++i) {
    const AnchorToAnchorRange& r = problem.anchor_ranges[i];
    if (r.first < 0 || r.first >= p || r.second < 0 || r.second >= p || r.first == r.second)
      throw InvalidInput("anchor_ranges", std::vector<std::size_t>{i},
                         "two different anchors in [0, " + value_text(p) + ")");
    if (!(r.range >= 0) || !std::isfinite(r.range))
      throw InvalidInput("anchor_ranges", {i}, "a finite range >= 0", value_text(r.range));
  }
}

/// The ranges grouped by position (CSR); positions with fewer than d + 1 ranges float and are
/// left out (counted in `result`).
SurveyLayout group_ranges_by_position(const SurveyProblem& problem, SurveyResult& result) {
  const int d = problem.dimension, m = problem.position_count;
  SurveyLayout layout;
  layout.d = d;
  layout.position_begin.assign(static_cast<std::size_t>(m) + 1, 0);
  for (const SurveyRange& r : problem.ranges)
    ++layout.position_begin[static_cast<std::size_t>(r.position) + 1];
  for (int k = 0; k < m; ++k) layout.position_begin[k + 1] += layout.position_begin[k];
  layout.by_position.resize(problem.ranges.size());
  {
    std::vector<int> fill(layout.position_begin.begin(), layout.position_begin.end() - 1);
    for (std::size_t i = 0; i < problem.ranges.size(); ++i)
      layout.by_position[static_cast<std::size_t>(fill[problem.ranges[i].position]++)] = static_cast<int>(i);
  }
  layout.included.assign(static_cast<std::size_t>(m), 0);
  for (int k = 0; k < m; ++k) {
    const int count = layout.position_begin[k + 1] - layout.position_begin[k];
    if (count >= d + 1) {
      layout.included[k] = 1;
    } else {
      ++result.positions_left_out;
      result.ranges_left_out += count;
    }
  }
  return layout;
}

/// How many of the solve's ranges each anchor has; throws for an anchor with fewer than d + 1
/// (its position is not determined).
std::vector<int> anchor_sightings(const SurveyContext& s) {
  const SurveyLayout& layout = s.layout;
  const int d = s.d, p = s.p;
  std::vector<int> seen_from(static_cast<std::size_t>(p), 0);
  for (int k = 0; k < s.m; ++k) {
    if (!layout.included[k]) continue;
    for (int i = layout.position_begin[k]; i < layout.position_begin[k + 1]; ++i)
      ++seen_from[s.problem.ranges[layout.by_position[i]].anchor];
  }
  for (int j = 0; j < p; ++j)
    if (seen_from[j] < d + 1)
      throw InvalidInput("anchor", {static_cast<std::size_t>(j)},
                         "ranges from at least " + value_text(d + 1) + " tag positions (each with " +
                             value_text(d + 1) + " or more anchors)",
                         value_text(seen_from[j]));
  return seen_from;
}

/// Runs the chosen solver from a start (anchors_held: only the tag positions move, each on
/// its own: a cheap solve).
class StartSolver {
 public:
  explicit StartSolver(const SurveyContext& s)
      : s_(s),
        ceres_solve_(s.options.solver == SurveySolver::ceres
                         ? detail::make_ceres_survey_solver(s.problem, s.layout, s.dz, s.options)
                         : detail::SurveyStartSolver()) {}

  void operator()(SurveyStart& s, int iterations, bool anchors_held = false) const {
    const SurveyOptions& options = s_.options;
    const auto& ceres_solve = ceres_solve_;
    if (options.solver == SurveySolver::ceres) return ceres_solve(s, iterations, anchors_held);
    const detail::SchurOutcome o = detail::schur_levenberg_marquardt(
        s_.problem, s_.layout, s_.dz, options, iterations, anchors_held, s.anchors, s.positions);
    s.cost = o.cost;
    s.iterations = o.iterations;
    s.converged = o.converged;
    s.message = o.message;
  }

 private:
  const SurveyContext& s_;
  const detail::SurveyStartSolver ceres_solve_;
};

/// Each start solved for a few iterations; the index of the lowest cost (0 with one start).
int best_start(const SurveyContext& s, const StartSolver& solve, std::vector<SurveyStart>& solved) {
  int best = 0;
  if (solved.size() > 1 && !s.options.cancelled()) {
    for (std::size_t i = 0; i < solved.size(); ++i) {
      solve(solved[i], s.options.start_iterations);
      if (solved[i].cost < solved[static_cast<std::size_t>(best)].cost) best = static_cast<int>(i);
    }
  }
  return best;
}

/// Tag positions started from poor anchors can stay in a local minimum of their own
/// ranges and hold the anchors there (the usual 3-D failure). Fix them again from the
/// solved anchors; when the refixed positions alone (anchors held) reach a cost lower by
/// more than 0.1 % (a position in another basin, not the solver tolerance),
/// some were trapped: solve everything from there, and repeat while the cost falls.
/// Planar surveys skip it: a tag position's horizontal ranges to anchors around the room
/// leave it one basin, and the check costs a fix pass and a solve over every position.
/// False when cancelled.
bool refix_trapped_positions(const SurveyContext& s, const StartSolver& solve, SurveyStart& chosen,
                             SurveyResult& result) {
  const SurveyOptions& options = s.options;
  const int d = s.d, p = s.p, m = s.m;
  for (int round = 0; d == 3 && round < options.refix_rounds; ++round) {
    SurveyStart again;
    again.anchors = chosen.anchors;
    Eigen::MatrixXd positions = Eigen::Map<const Eigen::MatrixXd>(chosen.positions.data(), d, m);
    detail::fix_positions(s, Eigen::Map<const Eigen::MatrixXd>(chosen.anchors.data(), d, p), positions);
    again.positions.assign(positions.data(), positions.data() + positions.size());
    solve(again, options.max_iterations, /*anchors_held=*/true);
    if (options.cancelled()) return false;
    if (!(again.cost < chosen.cost * (1 - 1e-3))) break;
    solve(again, options.max_iterations);
    if (options.cancelled()) return false;
    if (!(again.cost < chosen.cost * (1 - 1e-3))) break;
    chosen.anchors = again.anchors;
    chosen.positions = again.positions;
    solve(chosen, options.max_iterations);  // converged already: its iterations and message
    ++result.refixes;
  }
  return true;
}

/// The reflection into the gauge's +y side (the solve keeps anchors 0 and 1 on the x axis).
/// With a prior the prior's handedness is kept: the proper alignment needs it.
Eigen::MatrixXd gauge_side_reflection(const SurveyContext& s, const Eigen::MatrixXd& anchors) {
  const int d = s.d, p = s.p;
  Eigen::MatrixXd reflect = Eigen::MatrixXd::Identity(d, d);
  if (!s.problem.prior && anchors(1, 2) < 0) reflect(1, 1) = -1;
  if (!s.problem.prior && d == 3 && p > 3 && anchors(2, 3) < 0) reflect(2, 2) = -1;
  return reflect;
}

/// The residuals' squares at the solution: all of them, and those within the rejection
/// threshold (the inliers).
struct ResidualSums {
  double sum2 = 0, sum2_in = 0;
  int in = 0;
};

/// The residuals at the solution: their sums, and the counts and RMS values in `result`.
ResidualSums residual_statistics(const SurveyContext& s, const Eigen::MatrixXd& anchors,
                                 const Eigen::MatrixXd& positions, SurveyResult& result) {
  const SurveyProblem& problem = s.problem;
  const SurveyLayout& layout = s.layout;
  const SurveyOptions& options = s.options;
  const double dz = s.dz;
  ResidualSums sums;
  double& sum2 = sums.sum2;
  double& sum2_in = sums.sum2_in;
  int& in = sums.in;
  const double reject = options.reject_factor * options.loss_scale;
  const auto account = [&](double e) {
    sum2 += e * e;
    ++result.ranges_used;
    if (std::abs(e) > reject) {
      ++result.ranges_rejected;
    } else {
      sum2_in += e * e;
      ++in;
    }
  };
  for (int k = 0; k < s.m; ++k) {
    if (!layout.included[k]) continue;
    for (int i = layout.position_begin[k]; i < layout.position_begin[k + 1]; ++i) {
      const SurveyRange& r = problem.ranges[layout.by_position[i]];
      account(r.range - std::sqrt((positions.col(k) - anchors.col(r.anchor)).squaredNorm() + dz * dz));
    }
  }
  for (const AnchorToAnchorRange& r : problem.anchor_ranges)
    account(r.range - (anchors.col(r.first) - anchors.col(r.second)).norm());
  result.residual_rms = result.ranges_used ? std::sqrt(sum2 / result.ranges_used) : 0.0;
  result.residual_rms_inliers = in ? std::sqrt(sum2_in / in) : 0.0;
  return sums;
}

/// An anchor seen only from a (nearly) collinear path has a mirror image across it: refused.
void check_mirror_images(const SurveyContext& s, const std::vector<int>& seen_from,
                         const Eigen::MatrixXd& positions) {
  const int d = s.d;
  const SurveyOptions& options = s.options;
  for (int j = 0; j < s.p; ++j) {
    Eigen::MatrixXd seen(d, seen_from[j]);
    int c = 0;
    for (const SurveyRange& r : s.problem.ranges)
      if (r.anchor == j && s.layout.included[r.position]) seen.col(c++) = positions.col(r.position);
    const AnchorGeometry g = analyze_anchor_geometry(seen);
    if (g.flatness < options.min_path_flatness)
      throw InvalidInput("anchor", {static_cast<std::size_t>(j)},
                         "ranges from tag positions that span " + value_text(d) + "-D",
                         std::string("a (nearly) ") + (d == 2 ? "collinear" : "coplanar") +
                             " path (flatness " + value_text(g.flatness) + " < " +
                             value_text(options.min_path_flatness) +
                             "): the anchor's mirror image across it fits the ranges as well");
  }
}

/// Per-anchor covariance in the gauge frame (reflected as the anchors were), scaled by the
/// inliers' residual variance, and the standard deviations in `result` (NaN without).
std::vector<Eigen::MatrixXd> anchor_covariance(const SurveyContext& s, const SurveyStart& chosen,
                                               const Eigen::MatrixXd& reflect, const ResidualSums& sums,
                                               SurveyResult& result) {
  const int d = s.d, p = s.p, m = s.m;
  const SurveyOptions& options = s.options;
  const double sum2_in = sums.sum2_in;
  const int in = sums.in;
  std::vector<Eigen::MatrixXd> cov(static_cast<std::size_t>(p), Eigen::MatrixXd::Zero(d, d));
  result.anchor_std = Eigen::MatrixXd::Constant(d, p, std::numeric_limits<double>::quiet_NaN());
  if (options.covariance) {
    // The scale is the inliers' residual variance: the robust loss already keeps the outliers
    // out of the fit, and their squares in the scale made the deviations several times the
    // actual errors (about 4x with 5 % NLOS ranges).
    const int free_parameters = d * (p - 1) - (d == 2 ? 1 : 3) + d * (m - result.positions_left_out);
    const double variance = in > free_parameters ? sum2_in / (in - free_parameters) : sum2_in;
    std::vector<Eigen::MatrixXd> unscaled;
    if (detail::schur_anchor_covariance(s.problem, s.layout, chosen.anchors.data(), chosen.positions.data(),
                                        s.dz, options, unscaled)) {
      for (int j = 1; j < p; ++j)
        cov[static_cast<std::size_t>(j)] = variance * reflect * unscaled[static_cast<std::size_t>(j)] * reflect;
      for (int j = 0; j < p; ++j)
        result.anchor_std.col(j) = cov[static_cast<std::size_t>(j)].diagonal().cwiseMax(0).cwiseSqrt();
    }
  }
  return cov;
}

/// With a prior: the anchors and positions moved onto it by the best proper rigid motion
/// (Kabsch), the deviations rotated with them, and how far the anchors are from the prior.
void align_to_prior(const SurveyContext& s, const std::vector<Eigen::MatrixXd>& cov, Eigen::MatrixXd& anchors,
                    Eigen::MatrixXd& positions, SurveyResult& result) {
  const SurveyProblem& problem = s.problem;
  const int d = s.d, p = s.p;
  KabschAligner aligner(d, p);
  aligner.align(anchors, *problem.prior);
  const Eigen::MatrixXd R = aligner.rotation();
  const Eigen::VectorXd t = aligner.translation();
  anchors = (R * anchors).colwise() + t;
  positions = (R * positions).colwise() + t;
  result.prior_rmsd = std::sqrt((anchors - *problem.prior).colwise().squaredNorm().mean());
  if (s.options.covariance && result.anchor_std.allFinite())
    for (int j = 0; j < p; ++j)
      result.anchor_std.col(j) =
          (R * cov[static_cast<std::size_t>(j)] * R.transpose()).diagonal().cwiseMax(0).cwiseSqrt();
}
}  // namespace

bool survey_solver_available(SurveySolver solver) {
  return solver == SurveySolver::schur || detail::survey_has_ceres();
}

void SurveyOptions::validate() const {
  if (!(loss_scale > 0 && std::isfinite(loss_scale)))
    throw InvalidInput("loss scale", "a finite number > 0 (metres)", value_text(loss_scale));
  if (max_iterations < 1) throw InvalidInput("max iterations", ">= 1", value_text(max_iterations));
  if (start_iterations < 1) throw InvalidInput("start iterations", ">= 1", value_text(start_iterations));
  if (refix_rounds < 0) throw InvalidInput("refix rounds", ">= 0", value_text(refix_rounds));
  if (!(reject_factor > 0)) throw InvalidInput("reject factor", "> 0", value_text(reject_factor));
  for (const auto& [name, value] : {std::pair{"function tolerance", function_tolerance},
                                    std::pair{"gradient tolerance", gradient_tolerance},
                                    std::pair{"parameter tolerance", parameter_tolerance}})
    if (!(value > 0 && value < 1)) throw InvalidInput(name, "a number in (0, 1)", value_text(value));
  if (!(min_path_flatness >= 0 && min_path_flatness < 1))
    throw InvalidInput("min path flatness", "[0, 1)", value_text(min_path_flatness));
}

SurveyResult survey_anchors(const SurveyProblem& problem, const SurveyOptions& options) {
  const auto started = std::chrono::steady_clock::now();
  options.validate();
  validate_survey_problem(problem);
  SurveyResult result;
  const int d = problem.dimension, p = problem.anchor_count, m = problem.position_count;
  const SurveyContext s{problem,
                        options,
                        group_ranges_by_position(problem, result),
                        d == 2 ? problem.anchor_height - problem.tag_height : 0.0,
                        d,
                        p,
                        m};
  const std::vector<int> seen_from = anchor_sightings(s);

  std::vector<SurveyStart> solved = detail::gauged_starts(s, detail::candidate_starts(s));
  const StartSolver solve(s);
  const int best = best_start(s, solve, solved);
  const auto cancelled = [&] {
    result.termination = "cancelled";
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    return result;
  };
  if (options.cancelled()) return cancelled();
  SurveyStart& chosen = solved[static_cast<std::size_t>(best)];
  solve(chosen, options.max_iterations);
  if (options.cancelled()) return cancelled();
  if (!refix_trapped_positions(s, solve, chosen, result)) return cancelled();
  result.starts = static_cast<int>(solved.size());
  result.chosen_start = best;
  result.iterations = chosen.iterations;
  result.termination = chosen.message;
  result.converged = chosen.converged;

  Eigen::MatrixXd anchors = Eigen::Map<const Eigen::MatrixXd>(chosen.anchors.data(), d, p);
  Eigen::MatrixXd positions = Eigen::Map<const Eigen::MatrixXd>(chosen.positions.data(), d, m);
  const Eigen::MatrixXd reflect = gauge_side_reflection(s, anchors);
  anchors = reflect * anchors;
  positions = reflect * positions;
  const ResidualSums sums = residual_statistics(s, anchors, positions, result);
  check_mirror_images(s, seen_from, positions);
  const std::vector<Eigen::MatrixXd> cov = anchor_covariance(s, chosen, reflect, sums, result);
  if (problem.prior) align_to_prior(s, cov, anchors, positions, result);
  for (int k = 0; k < m; ++k)
    if (!s.layout.included[k]) positions.col(k).setConstant(std::numeric_limits<double>::quiet_NaN());
  result.anchors = std::move(anchors);
  result.positions = std::move(positions);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return result;
}

}  // namespace dcoupling
