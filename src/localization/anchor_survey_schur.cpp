// The survey's own solver (SurveySolver::schur): Levenberg-Marquardt with the tag positions
// eliminated by their Schur complement, and the anchors' covariance by the same elimination.
// Both work one position at a time, so nothing is stored per range.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "anchor_survey_solve.hpp"

#include "dcoupling/localization/range_localizer.hpp"

namespace dcoupling::detail {
namespace {

/// The robust loss's weight rho'(s) at s = r^2: what Ceres' corrector scales a residual's
/// Jacobian by (sqrt of it) when rho'' <= 0, as for Huber beyond its scale and Cauchy everywhere.
double loss_weight(const SurveyOptions& options, double r) {
  const double s = r * r, a2 = options.loss_scale * options.loss_scale;
  if (options.loss == SurveyLoss::cauchy) return 1.0 / (1.0 + s / a2);
  return s <= a2 ? 1.0 : options.loss_scale / std::sqrt(s);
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

// The tag ranges' information J^T W J onto the anchors, each position eliminated by its
// Schur complement as it is built. False when a position's own block is singular.
bool add_tag_range_information(const SurveyProblem& problem, const SurveyLayout& layout,
                               const Eigen::Map<const Eigen::MatrixXd>& anchors, const double* position_data,
                               double dz, const SurveyOptions& options, Eigen::MatrixXd& information) {
  const int d = layout.d;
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
      const SurveyRange& r =
          problem.ranges[static_cast<std::size_t>(layout.by_position[static_cast<std::size_t>(begin + i)])];
      const Eigen::VectorXd diff = position - anchors.col(r.anchor);
      const double rho = std::sqrt(diff.squaredNorm() + dz2 + 1e-12);  // as TagRangeResidual
      u.col(i) = diff / rho;                                           // dr/da = u, dr/dp = -u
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
        information
            .block(d * anchor_of[static_cast<std::size_t>(i)], d * anchor_of[static_cast<std::size_t>(j)], d,
                   d)
            .noalias() -= c * u.col(i) * u.col(j).transpose();
      }
  }
  return true;
}

// The anchor-to-anchor ranges' information (they involve no position).
void add_anchor_range_information(const SurveyProblem& problem, int d,
                                  const Eigen::Map<const Eigen::MatrixXd>& anchors,
                                  const SurveyOptions& options, Eigen::MatrixXd& information) {
  for (const AnchorToAnchorRange& r : problem.anchor_ranges) {
    const Eigen::VectorXd diff = anchors.col(r.first) - anchors.col(r.second);
    const double rho = std::sqrt(diff.squaredNorm() + 1e-12);  // as AnchorRangeResidual
    const Eigen::VectorXd g = diff / rho;                      // dr/d(second) = g, dr/d(first) = -g
    const Eigen::MatrixXd block = loss_weight(options, r.range - rho) * g * g.transpose();
    information.block(d * r.first, d * r.first, d, d) += block;
    information.block(d * r.second, d * r.second, d, d) += block;
    information.block(d * r.first, d * r.second, d, d) -= block;
    information.block(d * r.second, d * r.first, d, d) -= block;
  }
}

// The per-anchor blocks of the information's inverse on the gauge's free coordinates (the
// fixed ones get 0). False when the reduced information is rank deficient.
bool invert_on_free_coordinates(const Eigen::MatrixXd& information, int d, int p,
                                std::vector<Eigen::MatrixXd>& cov) {
  const auto dp = static_cast<Eigen::Index>(d) * p;
  // The free coordinates (the gauge holds the others).
  std::vector<Eigen::Index> free;
  for (int j = 0; j < p; ++j)
    for (int c = 0; c < d; ++c)
      if (!(j == 0 || (j == 1 && c > 0) || (d == 3 && j == 2 && c == 2))) free.push_back(d * j + c);
  const auto f = static_cast<Eigen::Index>(free.size());
  Eigen::MatrixXd reduced(f, f);
  for (Eigen::Index i = 0; i < f; ++i)
    for (Eigen::Index j = 0; j < f; ++j)
      reduced(i, j) = information(free[static_cast<std::size_t>(i)], free[static_cast<std::size_t>(j)]);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(reduced);
  if (eig.info() != Eigen::Success) return false;
  const Eigen::VectorXd lambda = eig.eigenvalues();
  if (!(lambda.minCoeff() > 1e-14 * std::max(1e-300, lambda.maxCoeff()))) return false;  // rank deficient
  const Eigen::MatrixXd inverse =
      eig.eigenvectors() * lambda.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
  Eigen::MatrixXd full = Eigen::MatrixXd::Zero(dp, dp);
  for (Eigen::Index i = 0; i < f; ++i)
    for (Eigen::Index j = 0; j < f; ++j)
      full(free[static_cast<std::size_t>(i)], free[static_cast<std::size_t>(j)]) = inverse(i, j);
  cov.assign(static_cast<std::size_t>(p), Eigen::MatrixXd::Zero(d, d));
  for (int j = 0; j < p; ++j) cov[static_cast<std::size_t>(j)] = full.block(d * j, d * j, d, d);
  return true;
}

constexpr double kMinDiagonal = 1e-6, kMaxDiagonal = 1e32;  // Ceres' LM clamps of diag(J^T J)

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
class SchurLevenbergMarquardt {
 public:
  SchurLevenbergMarquardt(const SurveyProblem& problem, const SurveyLayout& layout, double dz,
                          const SurveyOptions& options, bool anchors_held, std::vector<double>& anchor_data,
                          std::vector<double>& position_data)
      : problem_(problem),
        layout_(layout),
        options_(options),
        d_(layout.d),
        dp_(static_cast<Eigen::Index>(layout.d) * problem.anchor_count),
        dz2_(layout.d == 2 ? dz * dz : 0.0),
        free_(anchors_held ? std::vector<Eigen::Index>{}
                           : free_anchor_coordinates(layout.d, problem.anchor_count)),
        f_(static_cast<Eigen::Index>(free_.size())),
        anchor_data_(anchor_data),
        position_data_(position_data),
        trial_anchors_(anchor_data.size()),
        trial_positions_(position_data.size()),
        S_(dp_, dp_),
        reduced_(f_, f_),
        b_(dp_),
        diag_aa_(dp_),
        gradient_a_(dp_),
        step_a_(Eigen::VectorXd::Zero(dp_)),
        reduced_b_(f_),
        u_(d_, 8),
        hpp_(d_, d_),
        damped_(d_, d_),
        gp_(d_),
        dpos_(d_) {}

  SchurOutcome run(int max_iterations);

 private:
  /// What pass 2 found: the trial point's cost, the model's predicted decrease and the squared
  /// norms of the step and of the current point.
  struct Trial {
    double cost = 0, predicted = 0, step2 = 0, x2 = 0;
  };

  int linearize(const double* anchors, const double* positions, int k);
  double anchor_range_cost(const double* anchors) const;
  double total_cost(const double* anchors, const double* positions);
  void position_block(int count, double mu);
  double eliminate_positions(double mu);
  void add_anchor_ranges();
  bool solve_anchor_step(double mu);
  Trial trial_step(double mu);

  const SurveyProblem& problem_;
  const SurveyLayout& layout_;
  const SurveyOptions& options_;
  const int d_;
  const Eigen::Index dp_;
  const double dz2_;
  const std::vector<Eigen::Index> free_;
  const Eigen::Index f_;
  std::vector<double>& anchor_data_;
  std::vector<double>& position_data_;
  std::vector<double> trial_anchors_, trial_positions_;
  Eigen::MatrixXd S_, reduced_;
  Eigen::VectorXd b_, diag_aa_, gradient_a_, step_a_, reduced_b_;
  // The last linearize(): position k's residuals e, u = de/dp (= -de/da), w = rho'.
  Eigen::MatrixXd u_;
  std::vector<double> w_, e_;
  std::vector<int> anchor_of_;
  // The last position_block(): H_pp, H_pp + mu D, g_p; v = H_pp^-1 u.
  Eigen::MatrixXd hpp_, damped_, v_;
  Eigen::VectorXd gp_, dpos_;
};

// The residuals of position k at (anchors, positions): e, u = de/dp (= -de/da), w = rho'.
int SchurLevenbergMarquardt::linearize(const double* anchors, const double* positions, int k) {
  const int d = d_;
  const int begin = layout_.position_begin[k], count = layout_.position_begin[k + 1] - begin;
  if (count > u_.cols()) u_.resize(d, count);
  w_.resize(static_cast<std::size_t>(count));
  e_.resize(static_cast<std::size_t>(count));
  anchor_of_.resize(static_cast<std::size_t>(count));
  const Eigen::Map<const Eigen::VectorXd> position(positions + static_cast<std::size_t>(k) * d, d);
  for (int i = 0; i < count; ++i) {
    const SurveyRange& r =
        problem_.ranges[static_cast<std::size_t>(layout_.by_position[static_cast<std::size_t>(begin + i)])];
    const Eigen::Map<const Eigen::VectorXd> anchor(anchors + static_cast<std::size_t>(r.anchor) * d, d);
    const double rho = std::sqrt((position - anchor).squaredNorm() + dz2_ + 1e-12);  // as TagRangeResidual
    u_.col(i) = (position - anchor) / rho;
    e_[static_cast<std::size_t>(i)] = rho - r.range;
    w_[static_cast<std::size_t>(i)] = loss_weight(options_, e_[static_cast<std::size_t>(i)]);
    anchor_of_[static_cast<std::size_t>(i)] = r.anchor;
  }
  return count;
}

double SchurLevenbergMarquardt::anchor_range_cost(const double* anchors) const {
  const int d = d_;
  double c = 0;
  for (const AnchorToAnchorRange& r : problem_.anchor_ranges) {
    const Eigen::Map<const Eigen::VectorXd> a(anchors + static_cast<std::size_t>(r.first) * d, d);
    const Eigen::Map<const Eigen::VectorXd> b2(anchors + static_cast<std::size_t>(r.second) * d, d);
    c += 0.5 * loss_value(options_, std::sqrt((a - b2).squaredNorm() + 1e-12) - r.range);
  }
  return c;
}

double SchurLevenbergMarquardt::total_cost(const double* anchors, const double* positions) {
  double c = anchor_range_cost(anchors);
  for (std::size_t k = 0; k < layout_.included.size(); ++k) {
    if (!layout_.included[k]) continue;
    const int count = linearize(anchors, positions, static_cast<int>(k));
    for (int i = 0; i < count; ++i) c += 0.5 * loss_value(options_, e_[static_cast<std::size_t>(i)]);
  }
  return c;
}

// Position k's damped block and gradient from the last linearize(): H_pp + mu D, g_p.
void SchurLevenbergMarquardt::position_block(int count, double mu) {
  hpp_.setZero();
  gp_.setZero();
  for (int i = 0; i < count; ++i) {
    const double wi = w_[static_cast<std::size_t>(i)];
    hpp_.noalias() += wi * u_.col(i) * u_.col(i).transpose();
    gp_.noalias() += wi * e_[static_cast<std::size_t>(i)] * u_.col(i);
  }
  damped_ = hpp_;
  for (int c = 0; c < d_; ++c) damped_(c, c) += mu * std::clamp(hpp_(c, c), kMinDiagonal, kMaxDiagonal);
}

// Pass 1 over the positions: each one's damped block eliminated onto the anchors (S, b, the
// anchors' gradient and diag(J^T W J)). Returns the positions' gradient max-norm.
double SchurLevenbergMarquardt::eliminate_positions(double mu) {
  const int d = d_;
  auto& S = S_;
  auto& u = u_;
  auto& w = w_;
  auto& e = e_;
  auto& anchor_of = anchor_of_;
  auto& v = v_;
  S.setZero();
  b_.setZero();
  diag_aa_.setZero();
  gradient_a_.setZero();
  double gradient_max = 0;
  for (std::size_t k = 0; k < layout_.included.size(); ++k) {
    if (!layout_.included[k]) continue;
    const int count = linearize(anchor_data_.data(), position_data_.data(), static_cast<int>(k));
    position_block(count, mu);
    gradient_max = std::max(gradient_max, gp_.cwiseAbs().maxCoeff());
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(damped_);
    v = ldlt.solve(u.leftCols(count));           // H_pp^-1 u_i
    const Eigen::VectorXd vg = ldlt.solve(gp_);  // H_pp^-1 g_p
    for (int i = 0; i < count; ++i) {
      const auto ai = static_cast<Eigen::Index>(d) * anchor_of[static_cast<std::size_t>(i)];
      const double wi = w[static_cast<std::size_t>(i)];
      S.block(ai, ai, d, d).noalias() += wi * u.col(i) * u.col(i).transpose();
      diag_aa_.segment(ai, d) += wi * u.col(i).cwiseAbs2();
      // g_a = -w e u; minus H_ap H_pp^-1 g_p with H_ap = -w u u^T.
      b_.segment(ai, d) += -wi * e[static_cast<std::size_t>(i)] * u.col(i) + wi * u.col(i).dot(vg) * u.col(i);
      gradient_a_.segment(ai, d) -= wi * e[static_cast<std::size_t>(i)] * u.col(i);
      for (int j = 0; j < count; ++j) {
        const auto aj = static_cast<Eigen::Index>(d) * anchor_of[static_cast<std::size_t>(j)];
        const double c = wi * w[static_cast<std::size_t>(j)] * u.col(i).dot(v.col(j));
        S.block(ai, aj, d, d).noalias() -= c * u.col(i) * u.col(j).transpose();
      }
    }
  }
  return gradient_max;
}

// The anchor-to-anchor ranges' terms of S, b, the gradient and diag(J^T W J).
void SchurLevenbergMarquardt::add_anchor_ranges() {
  const int d = d_;
  auto& S = S_;
  for (const AnchorToAnchorRange& r : problem_.anchor_ranges) {
    const Eigen::Map<const Eigen::VectorXd> a(anchor_data_.data() + static_cast<std::size_t>(r.first) * d, d);
    const Eigen::Map<const Eigen::VectorXd> c(anchor_data_.data() + static_cast<std::size_t>(r.second) * d,
                                              d);
    const double rho = std::sqrt((a - c).squaredNorm() + 1e-12);
    const Eigen::VectorXd g = (a - c) / rho;  // de/d(first) = g, de/d(second) = -g
    const double wr = loss_weight(options_, rho - r.range), er = rho - r.range;
    const Eigen::MatrixXd block = wr * g * g.transpose();
    const auto i1 = static_cast<Eigen::Index>(d) * r.first, i2 = static_cast<Eigen::Index>(d) * r.second;
    S.block(i1, i1, d, d) += block;
    S.block(i2, i2, d, d) += block;
    S.block(i1, i2, d, d) -= block;
    S.block(i2, i1, d, d) -= block;
    diag_aa_.segment(i1, d) += wr * g.cwiseAbs2();
    diag_aa_.segment(i2, d) += wr * g.cwiseAbs2();
    b_.segment(i1, d) += wr * er * g;
    b_.segment(i2, d) -= wr * er * g;
    gradient_a_.segment(i1, d) += wr * er * g;
    gradient_a_.segment(i2, d) -= wr * er * g;
  }
}

// The anchors' step from their damped reduced system on the free coordinates (zero when the
// anchors are held). False when the system cannot be solved.
bool SchurLevenbergMarquardt::solve_anchor_step(double mu) {
  step_a_.setZero();
  if (f_ == 0) return true;
  for (Eigen::Index i = 0; i < f_; ++i) {
    const auto fi = free_[static_cast<std::size_t>(i)];
    reduced_b_[i] = b_[fi];
    for (Eigen::Index j = 0; j < f_; ++j) reduced_(i, j) = S_(fi, free_[static_cast<std::size_t>(j)]);
    reduced_(i, i) += mu * std::clamp(diag_aa_[fi], kMinDiagonal, kMaxDiagonal);
  }
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(reduced_);
  const Eigen::VectorXd x = ldlt.solve(-reduced_b_);
  if (ldlt.info() != Eigen::Success || !x.allFinite()) return false;
  for (Eigen::Index i = 0; i < f_; ++i) step_a_[free_[static_cast<std::size_t>(i)]] = x[i];
  return true;
}

// Pass 2: each position's step, the trial point and the model's predicted decrease
// 1/2 (mu h^T D h - h^T g) (Nielsen), with (H + mu D) h = -g.
SchurLevenbergMarquardt::Trial SchurLevenbergMarquardt::trial_step(double mu) {
  const int d = d_;
  auto& anchor_data = anchor_data_;
  auto& position_data = position_data_;
  auto& step_a = step_a_;
  double predicted = 0, step2 = 0, x2 = 0;
  for (Eigen::Index i = 0; i < dp_; ++i) {
    trial_anchors_[static_cast<std::size_t>(i)] = anchor_data[static_cast<std::size_t>(i)] + step_a[i];
    step2 += step_a[i] * step_a[i];
    x2 += anchor_data[static_cast<std::size_t>(i)] * anchor_data[static_cast<std::size_t>(i)];
  }
  for (Eigen::Index i = 0; i < f_; ++i) {
    const auto fi = free_[static_cast<std::size_t>(i)];
    predicted += 0.5 * (mu * std::clamp(diag_aa_[fi], kMinDiagonal, kMaxDiagonal) * step_a[fi] * step_a[fi] -
                        step_a[fi] * gradient_a_[fi]);
  }
  double trial_cost = anchor_range_cost(trial_anchors_.data());
  for (std::size_t k = 0; k < layout_.included.size(); ++k) {
    const auto at = k * static_cast<std::size_t>(d);
    if (!layout_.included[k]) {
      for (int c = 0; c < d; ++c)
        trial_positions_[at + static_cast<std::size_t>(c)] = position_data[at + static_cast<std::size_t>(c)];
      continue;
    }
    const int count = linearize(anchor_data.data(), position_data.data(), static_cast<int>(k));
    position_block(count, mu);
    Eigen::VectorXd rhs = gp_;  // g_p + H_pa da, H_pa = -w u u^T
    for (int i = 0; i < count; ++i)
      rhs -= w_[static_cast<std::size_t>(i)] *
             u_.col(i).dot(
                 step_a.segment(static_cast<Eigen::Index>(d) * anchor_of_[static_cast<std::size_t>(i)], d)) *
             u_.col(i);
    dpos_ = -damped_.ldlt().solve(rhs);
    for (int c = 0; c < d; ++c) {
      const double x = position_data[at + static_cast<std::size_t>(c)];
      trial_positions_[at + static_cast<std::size_t>(c)] = x + dpos_[c];
      step2 += dpos_[c] * dpos_[c];
      x2 += x * x;
      predicted += 0.5 * (mu * std::clamp(hpp_(c, c), kMinDiagonal, kMaxDiagonal) * dpos_[c] * dpos_[c] -
                          dpos_[c] * gp_[c]);
    }
    const int again = linearize(trial_anchors_.data(), trial_positions_.data(), static_cast<int>(k));
    for (int i = 0; i < again; ++i) trial_cost += 0.5 * loss_value(options_, e_[static_cast<std::size_t>(i)]);
  }
  return {trial_cost, predicted, step2, x2};
}

// The iterations with the acceptance and stopping tests (Ceres').
SchurOutcome SchurLevenbergMarquardt::run(int max_iterations) {
  SchurOutcome out;
  out.cost = total_cost(anchor_data_.data(), position_data_.data());
  double mu = 1e-4, nu = 2;  // Ceres: initial trust region radius 1e4 = 1 / mu
  out.message = "maximum number of iterations reached";
  for (; out.iterations < max_iterations; ++out.iterations) {
    if (options_.cancelled()) {
      out.message = "cancelled";
      return out;
    }
    // Pass 1: the Schur complement onto the anchors and the gradient.
    double gradient_max = eliminate_positions(mu);
    add_anchor_ranges();
    for (Eigen::Index i = 0; i < f_; ++i)
      gradient_max = std::max(gradient_max, std::abs(gradient_a_[free_[static_cast<std::size_t>(i)]]));
    if (gradient_max <= options_.gradient_tolerance) {
      out.converged = true;
      out.message = "gradient tolerance reached (max-norm " + three_digits(gradient_max) + ")";
      return out;
    }
    if (!solve_anchor_step(mu)) {
      mu *= nu;
      nu *= 2;
      continue;
    }
    const Trial trial = trial_step(mu);
    const double step_norm = std::sqrt(trial.step2), x_norm = std::sqrt(trial.x2);
    if (step_norm <= options_.parameter_tolerance * (x_norm + options_.parameter_tolerance)) {
      out.converged = true;
      out.message =
          "parameter tolerance reached (relative step " + three_digits(step_norm / (x_norm + 1e-300)) + ")";
      return out;
    }
    const double ratio = trial.predicted > 0 ? (out.cost - trial.cost) / trial.predicted : -1;
    if (!(trial.cost < out.cost) || !(ratio > 1e-3)) {  // Ceres' min_relative_decrease
      mu *= nu;
      nu *= 2;
      continue;
    }
    const double change = out.cost - trial.cost;
    anchor_data_.swap(trial_anchors_);
    position_data_.swap(trial_positions_);
    const double previous = out.cost;
    out.cost = trial.cost;
    mu *= std::max(1.0 / 3.0, 1.0 - std::pow(2 * ratio - 1, 3));
    nu = 2;
    if (change <= options_.function_tolerance * previous) {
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

SchurOutcome schur_levenberg_marquardt(const SurveyProblem& problem, const SurveyLayout& layout, double dz,
                                       const SurveyOptions& options, int max_iterations, bool anchors_held,
                                       std::vector<double>& anchor_data, std::vector<double>& position_data) {
  SchurLevenbergMarquardt solver(problem, layout, dz, options, anchors_held, anchor_data, position_data);
  return solver.run(max_iterations);
}

bool schur_anchor_covariance(const SurveyProblem& problem, const SurveyLayout& layout,
                             const double* anchor_data, const double* position_data, double dz,
                             const SurveyOptions& options, std::vector<Eigen::MatrixXd>& cov) {
  const int d = layout.d, p = problem.anchor_count;
  const auto dp = static_cast<Eigen::Index>(d) * p;
  const Eigen::Map<const Eigen::MatrixXd> anchors(anchor_data, d, p);
  Eigen::MatrixXd information = Eigen::MatrixXd::Zero(dp, dp);
  if (!add_tag_range_information(problem, layout, anchors, position_data, dz, options, information))
    return false;
  add_anchor_range_information(problem, d, anchors, options, information);
  return invert_on_free_coordinates(information, d, p, cov);
}

}  // namespace dcoupling::detail
