// Joint anchors + tag path by robust nonlinear least squares: the survey's own
// Levenberg-Marquardt (SurveySolver::schur), or Ceres' through anchor_survey_ceres.cpp when
// built with it. Neither this file nor the public header sees Ceres.
#include "dcoupling/localization/anchor_survey.hpp"
#include "dcoupling/core/invalid_input.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>

#include "anchor_survey_solve.hpp"

#include "dcoupling/geometry/kabsch.hpp"
#include "dcoupling/localization/anchor_geometry.hpp"
#include "dcoupling/localization/range_localizer.hpp"

namespace dcoupling {
namespace {

/// Classical MDS: d coordinates whose distances best match `distance` (p x p).
Eigen::MatrixXd classical_mds(const Eigen::MatrixXd& distance, int d) {
  const auto p = distance.rows();
  const Eigen::MatrixXd centering =
      Eigen::MatrixXd::Identity(p, p) - Eigen::MatrixXd::Constant(p, p, 1.0 / p);
  const Eigen::MatrixXd gram = -0.5 * centering * distance.array().square().matrix() * centering;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(gram);
  Eigen::MatrixXd x(d, p);
  for (int k = 0; k < d; ++k) {
    const auto col = p - 1 - k;  // eigenvalues ascending
    x.row(k) = std::sqrt(std::max(eig.eigenvalues()[col], 0.0)) * eig.eigenvectors().col(col).transpose();
  }
  return x;
}

/// The rigid motion (with a reflection if needed) that puts anchor 0 at the origin, anchor 1
/// on +x, anchor 2 on the +y side (3-D: in z = 0, anchor 3 on the +z side). Applied to
/// anchors and positions together. Throws when the gauge anchors are degenerate.
/// With a prior, no reflection: the prior's handedness is kept for the proper alignment.
void to_gauge(Eigen::MatrixXd& anchors, Eigen::MatrixXd& positions, bool reflect) {
  const auto d = anchors.rows();
  const Eigen::VectorXd origin = anchors.col(0);
  anchors.colwise() -= origin;
  positions.colwise() -= origin;
  const double scale = std::max(1e-9, anchors.colwise().norm().maxCoeff());
  Eigen::MatrixXd frame(d, d);  // rows: the new axes
  const Eigen::VectorXd e1 = anchors.col(1);
  if (e1.norm() < 1e-6 * scale)
    throw InvalidInput("anchor", {1}, "apart from anchor 0 to fix the frame", "the same place");
  frame.row(0) = e1.normalized().transpose();
  Eigen::VectorXd e2 =
      anchors.col(2) - anchors.col(2).dot(frame.row(0).transpose()) * frame.row(0).transpose();
  if (e2.norm() < 1e-6 * scale)
    throw InvalidInput("anchor", {2}, "off the line through anchors 0 and 1 to fix the frame",
                       "it on the line");
  if (d == 2) {
    frame.row(1) << -frame(0, 1), frame(0, 0);  // +90 degrees: a proper rotation
  } else {
    frame.row(1) = e2.normalized().transpose();
    const Eigen::Vector3d a = frame.row(0).transpose(), b = frame.row(1).transpose();
    frame.row(2) = a.cross(b).transpose();
  }
  anchors = frame * anchors;
  positions = frame * positions;
  if (reflect && d == 2 && anchors(1, 2) < 0) {
    anchors.row(1) *= -1.0;
    positions.row(1) *= -1.0;
  }
  if (reflect && d == 3 && anchors.cols() > 3 && anchors(2, 3) < 0) {
    anchors.row(2) *= -1.0;
    positions.row(2) *= -1.0;
  }
  // Exactly on the gauge (rounding leaves 1e-16s), as the solve then holds them.
  anchors.col(0).setZero();
  anchors.col(1).tail(d - 1).setZero();
  if (d == 3) anchors(2, 2) = 0.0;
}

using detail::SurveyLayout;
using detail::SurveyStart;

/// The robust loss's weight rho'(s) at s = r^2: what Ceres' corrector scales a residual's
/// Jacobian by (sqrt of it) when rho'' <= 0, as for Huber beyond its scale and Cauchy everywhere.
double loss_weight(const SurveyOptions& options, double r) {
  const double s = r * r, a2 = options.loss_scale * options.loss_scale;
  if (options.loss == SurveyLoss::cauchy) return 1.0 / (1.0 + s / a2);
  return s <= a2 ? 1.0 : options.loss_scale / std::sqrt(s);
}

/// Per-anchor covariance blocks (gauge frame, unscaled) of the robustified Gauss-Newton
/// information J^T W J at the solution, the tag positions eliminated by their Schur complement
/// one at a time: O(ranges) time and O((d p)^2) memory, where ceres::Covariance factorised the
/// whole Jacobian (SPARSE_QR over every position: most of the survey's memory at 10^6 ranges).
/// The gauge's fixed coordinates (anchor 0; anchor 1 off x; 3-D anchor 2's z) are left out of
/// the inverse and get 0. False when the information is singular (as Covariance::Compute).
bool schur_anchor_covariance(const SurveyProblem& problem, const SurveyLayout& layout,
                             const double* anchor_data, const double* position_data, double dz,
                             const SurveyOptions& options, std::vector<Eigen::MatrixXd>& cov) {
  const int d = layout.d, p = problem.anchor_count;
  const auto dp = static_cast<Eigen::Index>(d) * p;
  const Eigen::Map<const Eigen::MatrixXd> anchors(anchor_data, d, p);
  Eigen::MatrixXd information = Eigen::MatrixXd::Zero(dp, dp);
  const double dz2 = d == 2 ? dz * dz : 0.0;
  std::vector<int> anchor_of;
  std::vector<double> weight;
  Eigen::MatrixXd u(d, kMaxLocalizerAnchors), v(d, kMaxLocalizerAnchors);
  Eigen::MatrixXd position_information(d, d);
  for (std::size_t k = 0; k < layout.included.size(); ++k) {
    if (!layout.included[k]) continue;
    const Eigen::Map<const Eigen::VectorXd> position(position_data + k * static_cast<std::size_t>(d), d);
    const int begin = layout.position_begin[k], count = layout.position_begin[k + 1] - begin;
    if (count > u.cols()) u.resize(d, count), v.resize(d, count);
    position_information.setZero();
    anchor_of.clear();
    weight.clear();
    for (int i = 0; i < count; ++i) {
      const SurveyRange& r = problem.ranges[static_cast<std::size_t>(layout.by_position[static_cast<std::size_t>(begin + i)])];
      const Eigen::VectorXd diff = position - anchors.col(r.anchor);
      const double rho = std::sqrt(diff.squaredNorm() + dz2 + 1e-12);  // as TagRangeResidual
      u.col(i) = diff / rho;  // dr/da = u, dr/dp = -u
      const double w = loss_weight(options, r.range - rho);
      position_information.noalias() += w * u.col(i) * u.col(i).transpose();
      information.block(d * r.anchor, d * r.anchor, d, d).noalias() += w * u.col(i) * u.col(i).transpose();
      anchor_of.push_back(r.anchor);
      weight.push_back(w);
    }
    // The Schur complement: S -= H_ap H_pp^-1 H_pa, H_pa for anchor a = -w_a u_a u_a^T, so the
    // (a, b) block loses w_a w_b (u_a^T H_pp^-1 u_b) u_a u_b^T.
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(position_information);
    if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0)) return false;
    v.leftCols(count) = ldlt.solve(u.leftCols(count));
    for (int i = 0; i < count; ++i)
      for (int j = 0; j < count; ++j) {
        const double c = weight[static_cast<std::size_t>(i)] * weight[static_cast<std::size_t>(j)] *
                         u.col(i).dot(v.col(j));
        information.block(d * anchor_of[static_cast<std::size_t>(i)], d * anchor_of[static_cast<std::size_t>(j)], d, d)
            .noalias() -= c * u.col(i) * u.col(j).transpose();
      }
  }
  for (const AnchorToAnchorRange& r : problem.anchor_ranges) {
    const Eigen::VectorXd diff = anchors.col(r.first) - anchors.col(r.second);
    const double rho = std::sqrt(diff.squaredNorm() + 1e-12);  // as AnchorRangeResidual
    const Eigen::VectorXd g = diff / rho;  // dr/d(second) = g, dr/d(first) = -g
    const Eigen::MatrixXd block = loss_weight(options, r.range - rho) * g * g.transpose();
    information.block(d * r.first, d * r.first, d, d) += block;
    information.block(d * r.second, d * r.second, d, d) += block;
    information.block(d * r.first, d * r.second, d, d) -= block;
    information.block(d * r.second, d * r.first, d, d) -= block;
  }
  // The free coordinates (the gauge holds the others).
  std::vector<Eigen::Index> free;
  for (int j = 0; j < p; ++j)
    for (int c = 0; c < d; ++c)
      if (!(j == 0 || (j == 1 && c > 0) || (d == 3 && j == 2 && c == 2))) free.push_back(d * j + c);
  const auto f = static_cast<Eigen::Index>(free.size());
  Eigen::MatrixXd reduced(f, f);
  for (Eigen::Index i = 0; i < f; ++i)
    for (Eigen::Index j = 0; j < f; ++j) reduced(i, j) = information(free[static_cast<std::size_t>(i)], free[static_cast<std::size_t>(j)]);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(reduced);
  if (eig.info() != Eigen::Success) return false;
  const Eigen::VectorXd lambda = eig.eigenvalues();
  if (!(lambda.minCoeff() > 1e-14 * std::max(1e-300, lambda.maxCoeff()))) return false;  // rank deficient
  const Eigen::MatrixXd inverse = eig.eigenvectors() * lambda.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
  Eigen::MatrixXd full = Eigen::MatrixXd::Zero(dp, dp);
  for (Eigen::Index i = 0; i < f; ++i)
    for (Eigen::Index j = 0; j < f; ++j) full(free[static_cast<std::size_t>(i)], free[static_cast<std::size_t>(j)]) = inverse(i, j);
  cov.assign(static_cast<std::size_t>(p), Eigen::MatrixXd::Zero(d, d));
  for (int j = 0; j < p; ++j) cov[static_cast<std::size_t>(j)] = full.block(d * j, d * j, d, d);
  return true;
}

/// The robust loss rho(s) at s = r^2 (Ceres' HuberLoss / CauchyLoss): the cost is 1/2 sum rho.
double loss_value(const SurveyOptions& options, double r) {
  const double s = r * r, a = options.loss_scale, a2 = a * a;
  if (options.loss == SurveyLoss::cauchy) return a2 * std::log1p(s / a2);
  return s <= a2 ? s : 2 * a * std::sqrt(s) - a2;
}

/// The gauge's free anchor coordinates (anchor 0 fixed; anchor 1 only along x; 3-D anchor 2 in
/// z = 0), as indices into the d p anchor vector.
std::vector<Eigen::Index> free_anchor_coordinates(int d, int p) {
  std::vector<Eigen::Index> free;
  for (int j = 0; j < p; ++j)
    for (int c = 0; c < d; ++c)
      if (!(j == 0 || (j == 1 && c > 0) || (d == 3 && j == 2 && c == 2))) free.push_back(d * j + c);
  return free;
}

std::string three_digits(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", v);
  return text;
}

struct SchurOutcome {
  double cost = 0;
  int iterations = 0;
  bool converged = false;
  std::string message;
};

/// Levenberg-Marquardt on 1/2 sum rho(e^2) over the tag ranges (and anchor-to-anchor ranges),
/// e = sqrt(|p - a|^2 + dz^2) - r, with the robust weights w = rho'(e^2) in J^T W J (what Ceres'
/// corrector does when rho'' <= 0: Huber beyond its scale, Cauchy everywhere, so the same
/// stationary points). Each iteration is two passes over the positions: the first builds
/// every position's d x d block H_pp (damped), eliminates it and accumulates the Schur
/// complement S = H_aa - sum H_ap H_pp^-1 H_pa and its right-hand side onto the anchors'
/// free coordinates; after S da = -b, the second recovers each position's step
/// dp = -H_pp^-1 (g_p + H_pa da) and the trial cost. Nothing is stored per range or per
/// position but the positions themselves (current and trial). The steps are accepted when
/// they lower the cost; the damping follows the gain ratio (Nielsen), as Ceres' LM does; the
/// stopping tests are Ceres': relative cost change, gradient max-norm, relative step.
SchurOutcome schur_levenberg_marquardt(const SurveyProblem& problem, const SurveyLayout& layout, double dz,
                                       const SurveyOptions& options, int max_iterations, bool anchors_held,
                                       std::vector<double>& anchor_data, std::vector<double>& position_data) {
  const int d = layout.d, p = problem.anchor_count;
  const auto dp = static_cast<Eigen::Index>(d) * p;
  const double dz2 = d == 2 ? dz * dz : 0.0;
  const std::vector<Eigen::Index> free =
      anchors_held ? std::vector<Eigen::Index>{} : free_anchor_coordinates(d, p);
  const auto f = static_cast<Eigen::Index>(free.size());
  std::vector<double> trial_anchors(anchor_data.size()), trial_positions(position_data.size());
  Eigen::MatrixXd S(dp, dp), reduced(f, f);
  Eigen::VectorXd b(dp), diag_aa(dp), gradient_a(dp), step_a = Eigen::VectorXd::Zero(dp), reduced_b(f);
  Eigen::MatrixXd u(d, 8);
  std::vector<double> w, e;
  std::vector<int> anchor_of;
  Eigen::MatrixXd hpp(d, d), damped(d, d), v;
  Eigen::VectorXd gp(d), dpos(d);
  constexpr double kMinDiagonal = 1e-6, kMaxDiagonal = 1e32;  // Ceres' LM clamps of diag(J^T J)

  // The residuals of position k at (anchors, positions): e, u = de/dp (= -de/da), w = rho'.
  const auto linearize = [&](const double* anchors, const double* positions, int k) {
    const int begin = layout.position_begin[k], count = layout.position_begin[k + 1] - begin;
    if (count > u.cols()) u.resize(d, count);
    w.resize(static_cast<std::size_t>(count));
    e.resize(static_cast<std::size_t>(count));
    anchor_of.resize(static_cast<std::size_t>(count));
    const Eigen::Map<const Eigen::VectorXd> position(positions + static_cast<std::size_t>(k) * d, d);
    for (int i = 0; i < count; ++i) {
      const SurveyRange& r =
          problem.ranges[static_cast<std::size_t>(layout.by_position[static_cast<std::size_t>(begin + i)])];
      const Eigen::Map<const Eigen::VectorXd> anchor(anchors + static_cast<std::size_t>(r.anchor) * d, d);
      const double rho = std::sqrt((position - anchor).squaredNorm() + dz2 + 1e-12);  // as TagRangeResidual
      u.col(i) = (position - anchor) / rho;
      e[static_cast<std::size_t>(i)] = rho - r.range;
      w[static_cast<std::size_t>(i)] = loss_weight(options, e[static_cast<std::size_t>(i)]);
      anchor_of[static_cast<std::size_t>(i)] = r.anchor;
    }
    return count;
  };
  const auto anchor_range_cost = [&](const double* anchors) {
    double c = 0;
    for (const AnchorToAnchorRange& r : problem.anchor_ranges) {
      const Eigen::Map<const Eigen::VectorXd> a(anchors + static_cast<std::size_t>(r.first) * d, d);
      const Eigen::Map<const Eigen::VectorXd> b2(anchors + static_cast<std::size_t>(r.second) * d, d);
      c += 0.5 * loss_value(options, std::sqrt((a - b2).squaredNorm() + 1e-12) - r.range);
    }
    return c;
  };
  const auto total_cost = [&](const double* anchors, const double* positions) {
    double c = anchor_range_cost(anchors);
    for (std::size_t k = 0; k < layout.included.size(); ++k) {
      if (!layout.included[k]) continue;
      const int count = linearize(anchors, positions, static_cast<int>(k));
      for (int i = 0; i < count; ++i) c += 0.5 * loss_value(options, e[static_cast<std::size_t>(i)]);
    }
    return c;
  };
  // Position k's damped block and gradient from the last linearize(): H_pp + mu D, g_p.
  const auto position_block = [&](int count, double mu) {
    hpp.setZero();
    gp.setZero();
    for (int i = 0; i < count; ++i) {
      const double wi = w[static_cast<std::size_t>(i)];
      hpp.noalias() += wi * u.col(i) * u.col(i).transpose();
      gp.noalias() += wi * e[static_cast<std::size_t>(i)] * u.col(i);
    }
    damped = hpp;
    for (int c = 0; c < d; ++c) damped(c, c) += mu * std::clamp(hpp(c, c), kMinDiagonal, kMaxDiagonal);
  };

  SchurOutcome out;
  out.cost = total_cost(anchor_data.data(), position_data.data());
  double mu = 1e-4, nu = 2;  // Ceres: initial trust region radius 1e4 = 1 / mu
  out.message = "maximum number of iterations reached";
  for (; out.iterations < max_iterations; ++out.iterations) {
    if (options.cancelled()) {
      out.message = "cancelled";
      return out;
    }
    // Pass 1: the Schur complement onto the anchors and the gradient.
    S.setZero();
    b.setZero();
    diag_aa.setZero();
    gradient_a.setZero();
    double gradient_max = 0;
    for (std::size_t k = 0; k < layout.included.size(); ++k) {
      if (!layout.included[k]) continue;
      const int count = linearize(anchor_data.data(), position_data.data(), static_cast<int>(k));
      position_block(count, mu);
      gradient_max = std::max(gradient_max, gp.cwiseAbs().maxCoeff());
      const Eigen::LDLT<Eigen::MatrixXd> ldlt(damped);
      v = ldlt.solve(u.leftCols(count));          // H_pp^-1 u_i
      const Eigen::VectorXd vg = ldlt.solve(gp);  // H_pp^-1 g_p
      for (int i = 0; i < count; ++i) {
        const auto ai = static_cast<Eigen::Index>(d) * anchor_of[static_cast<std::size_t>(i)];
        const double wi = w[static_cast<std::size_t>(i)];
        S.block(ai, ai, d, d).noalias() += wi * u.col(i) * u.col(i).transpose();
        diag_aa.segment(ai, d) += wi * u.col(i).cwiseAbs2();
        // g_a = -w e u; minus H_ap H_pp^-1 g_p with H_ap = -w u u^T.
        b.segment(ai, d) +=
            -wi * e[static_cast<std::size_t>(i)] * u.col(i) + wi * u.col(i).dot(vg) * u.col(i);
        gradient_a.segment(ai, d) -= wi * e[static_cast<std::size_t>(i)] * u.col(i);
        for (int j = 0; j < count; ++j) {
          const auto aj = static_cast<Eigen::Index>(d) * anchor_of[static_cast<std::size_t>(j)];
          const double c = wi * w[static_cast<std::size_t>(j)] * u.col(i).dot(v.col(j));
          S.block(ai, aj, d, d).noalias() -= c * u.col(i) * u.col(j).transpose();
        }
      }
    }
    for (const AnchorToAnchorRange& r : problem.anchor_ranges) {
      const Eigen::Map<const Eigen::VectorXd> a(anchor_data.data() + static_cast<std::size_t>(r.first) * d,
                                                d);
      const Eigen::Map<const Eigen::VectorXd> c(anchor_data.data() + static_cast<std::size_t>(r.second) * d,
                                                d);
      const double rho = std::sqrt((a - c).squaredNorm() + 1e-12);
      const Eigen::VectorXd g = (a - c) / rho;  // de/d(first) = g, de/d(second) = -g
      const double wr = loss_weight(options, rho - r.range), er = rho - r.range;
      const Eigen::MatrixXd block = wr * g * g.transpose();
      const auto i1 = static_cast<Eigen::Index>(d) * r.first, i2 = static_cast<Eigen::Index>(d) * r.second;
      S.block(i1, i1, d, d) += block;
      S.block(i2, i2, d, d) += block;
      S.block(i1, i2, d, d) -= block;
      S.block(i2, i1, d, d) -= block;
      diag_aa.segment(i1, d) += wr * g.cwiseAbs2();
      diag_aa.segment(i2, d) += wr * g.cwiseAbs2();
      b.segment(i1, d) += wr * er * g;
      b.segment(i2, d) -= wr * er * g;
      gradient_a.segment(i1, d) += wr * er * g;
      gradient_a.segment(i2, d) -= wr * er * g;
    }
    for (Eigen::Index i = 0; i < f; ++i)
      gradient_max = std::max(gradient_max, std::abs(gradient_a[free[static_cast<std::size_t>(i)]]));
    if (gradient_max <= options.gradient_tolerance) {
      out.converged = true;
      out.message = "gradient tolerance reached (max-norm " + three_digits(gradient_max) + ")";
      return out;
    }
    // The anchors' damped reduced system on the free coordinates.
    step_a.setZero();
    if (f > 0) {
      for (Eigen::Index i = 0; i < f; ++i) {
        const auto fi = free[static_cast<std::size_t>(i)];
        reduced_b[i] = b[fi];
        for (Eigen::Index j = 0; j < f; ++j) reduced(i, j) = S(fi, free[static_cast<std::size_t>(j)]);
        reduced(i, i) += mu * std::clamp(diag_aa[fi], kMinDiagonal, kMaxDiagonal);
      }
      const Eigen::LDLT<Eigen::MatrixXd> ldlt(reduced);
      const Eigen::VectorXd x = ldlt.solve(-reduced_b);
      if (ldlt.info() != Eigen::Success || !x.allFinite()) {
        mu *= nu;
        nu *= 2;
        continue;
      }
      for (Eigen::Index i = 0; i < f; ++i) step_a[free[static_cast<std::size_t>(i)]] = x[i];
    }
    // Pass 2: each position's step, the trial point and the model's predicted decrease
    // 1/2 (mu h^T D h - h^T g) (Nielsen), with (H + mu D) h = -g.
    double predicted = 0, step2 = 0, x2 = 0;
    for (Eigen::Index i = 0; i < dp; ++i) {
      trial_anchors[static_cast<std::size_t>(i)] = anchor_data[static_cast<std::size_t>(i)] + step_a[i];
      step2 += step_a[i] * step_a[i];
      x2 += anchor_data[static_cast<std::size_t>(i)] * anchor_data[static_cast<std::size_t>(i)];
    }
    for (Eigen::Index i = 0; i < f; ++i) {
      const auto fi = free[static_cast<std::size_t>(i)];
      predicted += 0.5 * (mu * std::clamp(diag_aa[fi], kMinDiagonal, kMaxDiagonal) * step_a[fi] * step_a[fi] -
                          step_a[fi] * gradient_a[fi]);
    }
    double trial_cost = anchor_range_cost(trial_anchors.data());
    for (std::size_t k = 0; k < layout.included.size(); ++k) {
      const auto at = k * static_cast<std::size_t>(d);
      if (!layout.included[k]) {
        for (int c = 0; c < d; ++c)
          trial_positions[at + static_cast<std::size_t>(c)] = position_data[at + static_cast<std::size_t>(c)];
        continue;
      }
      const int count = linearize(anchor_data.data(), position_data.data(), static_cast<int>(k));
      position_block(count, mu);
      Eigen::VectorXd rhs = gp;  // g_p + H_pa da, H_pa = -w u u^T
      for (int i = 0; i < count; ++i)
        rhs -= w[static_cast<std::size_t>(i)] *
               u.col(i).dot(
                   step_a.segment(static_cast<Eigen::Index>(d) * anchor_of[static_cast<std::size_t>(i)], d)) *
               u.col(i);
      dpos = -damped.ldlt().solve(rhs);
      for (int c = 0; c < d; ++c) {
        const double x = position_data[at + static_cast<std::size_t>(c)];
        trial_positions[at + static_cast<std::size_t>(c)] = x + dpos[c];
        step2 += dpos[c] * dpos[c];
        x2 += x * x;
        predicted += 0.5 * (mu * std::clamp(hpp(c, c), kMinDiagonal, kMaxDiagonal) * dpos[c] * dpos[c] -
                            dpos[c] * gp[c]);
      }
      const int again = linearize(trial_anchors.data(), trial_positions.data(), static_cast<int>(k));
      for (int i = 0; i < again; ++i) trial_cost += 0.5 * loss_value(options, e[static_cast<std::size_t>(i)]);
    }
    const double step_norm = std::sqrt(step2), x_norm = std::sqrt(x2);
    if (step_norm <= options.parameter_tolerance * (x_norm + options.parameter_tolerance)) {
      out.converged = true;
      out.message =
          "parameter tolerance reached (relative step " + three_digits(step_norm / (x_norm + 1e-300)) + ")";
      return out;
    }
    const double ratio = predicted > 0 ? (out.cost - trial_cost) / predicted : -1;
    if (!(trial_cost < out.cost) || !(ratio > 1e-3)) {  // Ceres' min_relative_decrease
      mu *= nu;
      nu *= 2;
      continue;
    }
    const double change = out.cost - trial_cost;
    anchor_data.swap(trial_anchors);
    position_data.swap(trial_positions);
    const double previous = out.cost;
    out.cost = trial_cost;
    mu *= std::max(1.0 / 3.0, 1.0 - std::pow(2 * ratio - 1, 3));
    nu = 2;
    if (change <= options.function_tolerance * previous) {
      ++out.iterations;
      out.converged = true;
      out.message =
          "function tolerance reached (|cost change| / cost " + three_digits(change / previous) + ")";
      return out;
    }
  }
  return out;
}

}  // namespace

bool survey_solver_available(SurveySolver solver) {
  return solver == SurveySolver::schur || detail::survey_has_ceres();
}

void SurveyOptions::validate() const {
  if (!(loss_scale > 0 && std::isfinite(loss_scale)))
    throw InvalidInput("loss scale", "a finite number > 0 (metres)", std::to_string(loss_scale));
  if (max_iterations < 1) throw InvalidInput("max iterations", ">= 1", std::to_string(max_iterations));
  if (start_iterations < 1) throw InvalidInput("start iterations", ">= 1", std::to_string(start_iterations));
  if (refix_rounds < 0) throw InvalidInput("refix rounds", ">= 0", std::to_string(refix_rounds));
  if (!(reject_factor > 0)) throw InvalidInput("reject factor", "> 0", std::to_string(reject_factor));
  for (const auto& [name, value] : {std::pair{"function tolerance", function_tolerance},
                                    std::pair{"gradient tolerance", gradient_tolerance},
                                    std::pair{"parameter tolerance", parameter_tolerance}})
    if (!(value > 0 && value < 1)) throw InvalidInput(name, "a number in (0, 1)", std::to_string(value));
  if (!(min_path_flatness >= 0 && min_path_flatness < 1))
    throw InvalidInput("min path flatness", "[0, 1)", std::to_string(min_path_flatness));
}

SurveyResult survey_anchors(const SurveyProblem& problem, const SurveyOptions& options) {
  const auto started = std::chrono::steady_clock::now();
  options.validate();
  const int d = problem.dimension;
  const int p = problem.anchor_count;
  const int m = problem.position_count;
  if (d != 2 && d != 3) throw InvalidInput("dimension", "2 or 3", std::to_string(d));
  if (p < d + 1)
    throw InvalidInput("anchors",
                       "at least " + std::to_string(d + 1) + " for a " + std::to_string(d) + "-D survey",
                       std::to_string(p));
  if (p > kMaxLocalizerAnchors)
    throw InvalidInput("anchors", "at most " + std::to_string(kMaxLocalizerAnchors), std::to_string(p));
  if (m < 0) throw InvalidInput("positions", "a count >= 0", std::to_string(m));
  if (problem.prior &&
      (problem.prior->rows() != d || problem.prior->cols() != p || !problem.prior->allFinite()))
    throw InvalidInput("prior", std::to_string(d) + " x " + std::to_string(p) + " finite coordinates",
                       std::to_string(problem.prior->rows()) + " x " + std::to_string(problem.prior->cols()));
  const double dz = d == 2 ? problem.anchor_height - problem.tag_height : 0.0;
  if (!std::isfinite(dz)) throw InvalidInput("heights", "finite numbers");
  for (std::size_t i = 0; i < problem.ranges.size(); ++i) {
    const SurveyRange& r = problem.ranges[i];
    if (r.anchor < 0 || r.anchor >= p || r.position < 0 || r.position >= m)
      throw InvalidInput(
          "ranges", {i},
          "anchor in [0, " + std::to_string(p) + ") and position in [0, " + std::to_string(m) + ")",
          std::to_string(r.anchor) + ", " + std::to_string(r.position));
    if (!(r.range >= 0) || !std::isfinite(r.range))
      throw InvalidInput("ranges", {i}, "a finite range >= 0", std::to_string(r.range));
  }
  for (std::size_t i = 0; i < problem.anchor_ranges.size(); ++i) {
    const AnchorToAnchorRange& r = problem.anchor_ranges[i];
    if (r.first < 0 || r.first >= p || r.second < 0 || r.second >= p || r.first == r.second)
      throw InvalidInput("anchor_ranges", std::vector<std::size_t>{i},
                         "two different anchors in [0, " + std::to_string(p) + ")");
    if (!(r.range >= 0) || !std::isfinite(r.range))
      throw InvalidInput("anchor_ranges", {i}, "a finite range >= 0", std::to_string(r.range));
  }

  // Ranges grouped by position; positions with too few ranges float and are left out.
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
  SurveyResult result;
  layout.included.assign(static_cast<std::size_t>(m), 0);
  std::vector<int> seen_from(static_cast<std::size_t>(p), 0);
  for (int k = 0; k < m; ++k) {
    const int count = layout.position_begin[k + 1] - layout.position_begin[k];
    if (count >= d + 1) {
      layout.included[k] = 1;
      for (int i = layout.position_begin[k]; i < layout.position_begin[k + 1]; ++i)
        ++seen_from[problem.ranges[layout.by_position[i]].anchor];
    } else {
      ++result.positions_left_out;
      result.ranges_left_out += count;
    }
  }
  for (int j = 0; j < p; ++j)
    if (seen_from[j] < d + 1)
      throw InvalidInput("anchor", {static_cast<std::size_t>(j)},
                         "ranges from at least " + std::to_string(d + 1) + " tag positions (each with " +
                             std::to_string(d + 1) + " or more anchors)",
                         std::to_string(seen_from[j]));

  // Horizontal ranges for the linear starts.
  const auto horizontal = [&](double r) { return std::sqrt(std::max(r * r - dz * dz, 0.0)); };

  // Candidate starting anchors.
  std::vector<Eigen::MatrixXd> starts;
  if (problem.prior) {
    starts.push_back(*problem.prior);
  } else {
    Eigen::MatrixXd lower = Eigen::MatrixXd::Zero(p, p);
    Eigen::MatrixXd upper = Eigen::MatrixXd::Constant(p, p, std::numeric_limits<double>::infinity());
    std::vector<double> at(static_cast<std::size_t>(p));
    std::vector<int> present;
    for (int k = 0; k < m; ++k) {
      if (!layout.included[k]) continue;
      present.clear();
      for (int i = layout.position_begin[k]; i < layout.position_begin[k + 1]; ++i) {
        const SurveyRange& r = problem.ranges[layout.by_position[i]];
        at[r.anchor] = horizontal(r.range);
        present.push_back(r.anchor);
      }
      for (int a : present)
        for (int b : present) {
          if (a >= b) continue;
          lower(a, b) = std::max(lower(a, b), std::abs(at[a] - at[b]));
          upper(a, b) = std::min(upper(a, b), at[a] + at[b]);
        }
    }
    double largest = 0;
    for (int a = 0; a < p; ++a)
      for (int b = a + 1; b < p; ++b)
        if (std::isfinite(upper(a, b))) largest = std::max(largest, upper(a, b));
    Eigen::MatrixXd measured = Eigen::MatrixXd::Constant(p, p, -1.0);
    for (const AnchorToAnchorRange& r : problem.anchor_ranges) {
      measured(std::min(r.first, r.second), std::max(r.first, r.second)) = r.range;
    }
    for (double mix : {1.0, 0.5, 0.0}) {  // upper bound, mean, lower bound
      Eigen::MatrixXd distance = Eigen::MatrixXd::Zero(p, p);
      for (int a = 0; a < p; ++a)
        for (int b = a + 1; b < p; ++b) {
          double value = measured(a, b);
          if (value < 0)
            value = std::isfinite(upper(a, b)) ? mix * upper(a, b) + (1 - mix) * lower(a, b) : largest;
          distance(a, b) = distance(b, a) = value;
        }
      starts.push_back(classical_mds(distance, d));
    }
  }

  // Solution storage per start: anchors then positions, d doubles each.
  std::vector<SurveyStart> solved;
  std::vector<RangeMeasurement> epoch;
  // Every tag position by the robust single-epoch fix from `anchors`; where there is none,
  // `positions` keeps what it held.
  const auto fix_positions = [&](const Eigen::MatrixXd& anchors, Eigen::MatrixXd& positions) {
    try {
      LocalizerOptions lo;
      lo.min_flatness = 0.0;
      RangeLocalizer localizer(anchors, lo);
      for (int k = 0; k < m; ++k) {
        if (!layout.included[k]) continue;
        if (options.cancelled()) break;  // a robust fix from poor starts can take milliseconds
        epoch.clear();
        for (int i = layout.position_begin[k]; i < layout.position_begin[k + 1]; ++i) {
          const SurveyRange& r = problem.ranges[layout.by_position[i]];
          epoch.push_back({r.anchor, horizontal(r.range)});
        }
        bool duplicate = false;
        std::uint64_t mask = 0;
        for (const auto& e : epoch) {
          if (mask >> e.anchor & 1U) duplicate = true;
          mask |= std::uint64_t{1} << e.anchor;
        }
        if (duplicate || p > kMaxLocalizerAnchors) continue;
        const LocateResult fix = localizer.locate(epoch);
        if (fix.status == LocateStatus::located && fix.linear.allFinite()) positions.col(k) = fix.linear;
      }
    } catch (const InvalidInput&) {
      // A degenerate start (MDS collapsed): positions at the centroid; the solve may still recover.
    }
  };
  for (const Eigen::MatrixXd& start_anchors : starts) {
    Eigen::MatrixXd anchors = start_anchors;
    Eigen::MatrixXd positions = anchors.rowwise().mean().replicate(1, m);
    fix_positions(anchors, positions);
    to_gauge(anchors, positions, !problem.prior.has_value());
    SurveyStart s;
    s.anchors.assign(anchors.data(), anchors.data() + anchors.size());
    s.positions.assign(positions.data(), positions.data() + positions.size());
    solved.push_back(std::move(s));
  }

  // anchors_held: only the tag positions move (each on its own: a cheap solve).
  const detail::SurveyStartSolver ceres_solve =
      options.solver == SurveySolver::ceres ? detail::make_ceres_survey_solver(problem, layout, dz, options)
                                            : detail::SurveyStartSolver();
  const auto solve = [&](SurveyStart& s, int iterations, bool anchors_held = false) {
    if (options.solver == SurveySolver::ceres) return ceres_solve(s, iterations, anchors_held);
    const SchurOutcome o = schur_levenberg_marquardt(problem, layout, dz, options, iterations, anchors_held,
                                                     s.anchors, s.positions);
    s.cost = o.cost;
    s.iterations = o.iterations;
    s.converged = o.converged;
    s.message = o.message;
  };
  int best = 0;
  if (solved.size() > 1 && !options.cancelled()) {
    for (std::size_t i = 0; i < solved.size(); ++i) {
      solve(solved[i], options.start_iterations);
      if (solved[i].cost < solved[static_cast<std::size_t>(best)].cost) best = static_cast<int>(i);
    }
  }
  const auto cancelled = [&] {
    result.termination = "cancelled";
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    return result;
  };
  if (options.cancelled()) return cancelled();
  SurveyStart& chosen = solved[static_cast<std::size_t>(best)];
  solve(chosen, options.max_iterations);
  if (options.cancelled()) return cancelled();
  // Tag positions started from poor anchors can stay in a local minimum of their own
  // ranges and hold the anchors there (the usual 3-D failure). Fix them again from the
  // solved anchors; when the refixed positions alone (anchors held) reach a cost lower by
  // more than 0.1 % (a position in another basin, not the solver tolerance),
  // some were trapped: solve everything from there, and repeat while the cost falls.
  // Planar surveys skip it: a tag position's horizontal ranges to anchors around the room
  // leave it one basin, and the check costs a fix pass and a solve over every position.
  for (int round = 0; d == 3 && round < options.refix_rounds; ++round) {
    SurveyStart again;
    again.anchors = chosen.anchors;
    Eigen::MatrixXd positions = Eigen::Map<const Eigen::MatrixXd>(chosen.positions.data(), d, m);
    fix_positions(Eigen::Map<const Eigen::MatrixXd>(chosen.anchors.data(), d, p), positions);
    again.positions.assign(positions.data(), positions.data() + positions.size());
    solve(again, options.max_iterations, /*anchors_held=*/true);
    if (options.cancelled()) return cancelled();
    if (!(again.cost < chosen.cost * (1 - 1e-3))) break;
    solve(again, options.max_iterations);
    if (options.cancelled()) return cancelled();
    if (!(again.cost < chosen.cost * (1 - 1e-3))) break;
    chosen.anchors = again.anchors;
    chosen.positions = again.positions;
    solve(chosen, options.max_iterations);  // converged already: its iterations and message
    ++result.refixes;
  }
  result.starts = static_cast<int>(solved.size());
  result.chosen_start = best;
  result.iterations = chosen.iterations;
  result.termination = chosen.message;
  result.converged = chosen.converged;

  Eigen::MatrixXd anchors = Eigen::Map<const Eigen::MatrixXd>(chosen.anchors.data(), d, p);
  Eigen::MatrixXd positions = Eigen::Map<const Eigen::MatrixXd>(chosen.positions.data(), d, m);
  // Reflection into the gauge's +y side (the solve keeps anchors 0 and 1 on the x axis).
  // With a prior the prior's handedness is kept: the proper alignment below needs it.
  Eigen::MatrixXd reflect = Eigen::MatrixXd::Identity(d, d);
  if (!problem.prior && anchors(1, 2) < 0) reflect(1, 1) = -1;
  if (!problem.prior && d == 3 && p > 3 && anchors(2, 3) < 0) reflect(2, 2) = -1;
  anchors = reflect * anchors;
  positions = reflect * positions;

  // Residuals at the solution.
  double sum2 = 0, sum2_in = 0;
  int in = 0;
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
  for (int k = 0; k < m; ++k) {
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

  // An anchor seen only from a (nearly) collinear path has a mirror image across it.
  for (int j = 0; j < p; ++j) {
    Eigen::MatrixXd seen(d, seen_from[j]);
    int c = 0;
    for (const SurveyRange& r : problem.ranges)
      if (r.anchor == j && layout.included[r.position]) seen.col(c++) = positions.col(r.position);
    const AnchorGeometry g = analyze_anchor_geometry(seen);
    if (g.flatness < options.min_path_flatness)
      throw InvalidInput("anchor", {static_cast<std::size_t>(j)},
                         "ranges from tag positions that span " + std::to_string(d) + "-D",
                         std::string("a (nearly) ") + (d == 2 ? "collinear" : "coplanar") +
                             " path (flatness " + std::to_string(g.flatness) + " < " +
                             std::to_string(options.min_path_flatness) +
                             "): the anchor's mirror image across it fits the ranges as well");
  }

  // Per-anchor covariance in the gauge frame, scaled by the inliers' residual variance.
  std::vector<Eigen::MatrixXd> cov(static_cast<std::size_t>(p), Eigen::MatrixXd::Zero(d, d));
  result.anchor_std = Eigen::MatrixXd::Constant(d, p, std::numeric_limits<double>::quiet_NaN());
  if (options.covariance) {
    // The scale is the inliers' residual variance: the robust loss already keeps the outliers
    // out of the fit, and their squares in the scale made the deviations several times the
    // actual errors (about 4x with 5 % NLOS ranges).
    const int free_parameters = d * (p - 1) - (d == 2 ? 1 : 3) + d * (m - result.positions_left_out);
    const double variance = in > free_parameters ? sum2_in / (in - free_parameters) : sum2_in;
    std::vector<Eigen::MatrixXd> unscaled;
    if (schur_anchor_covariance(problem, layout, chosen.anchors.data(), chosen.positions.data(), dz, options,
                                unscaled)) {
      for (int j = 1; j < p; ++j)
        cov[static_cast<std::size_t>(j)] = variance * reflect * unscaled[static_cast<std::size_t>(j)] * reflect;
      for (int j = 0; j < p; ++j)
        result.anchor_std.col(j) = cov[static_cast<std::size_t>(j)].diagonal().cwiseMax(0).cwiseSqrt();
    }
  }

  if (problem.prior) {
    KabschAligner aligner(d, p);
    aligner.align(anchors, *problem.prior);
    const Eigen::MatrixXd R = aligner.rotation();
    const Eigen::VectorXd t = aligner.translation();
    anchors = (R * anchors).colwise() + t;
    positions = (R * positions).colwise() + t;
    result.prior_rmsd = std::sqrt((anchors - *problem.prior).colwise().squaredNorm().mean());
    if (options.covariance && result.anchor_std.allFinite())
      for (int j = 0; j < p; ++j)
        result.anchor_std.col(j) =
            (R * cov[static_cast<std::size_t>(j)] * R.transpose()).diagonal().cwiseMax(0).cwiseSqrt();
  }
  for (int k = 0; k < m; ++k)
    if (!layout.included[k]) positions.col(k).setConstant(std::numeric_limits<double>::quiet_NaN());
  result.anchors = std::move(anchors);
  result.positions = std::move(positions);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return result;
}

}  // namespace dcoupling
