// The survey's optional Ceres back end (SurveySolver::ceres): built only when CMake finds Ceres
// (DCOUPLING_WITH_CERES), and the only file of the survey that sees Ceres.
#include <ceres/ceres.h>

#include <deque>
#include <memory>

#include "anchor_survey_solve.hpp"

namespace dcoupling::detail {
namespace {

// Analytic residuals (autodiff's jets and functor objects cost time and, at 10^6 ranges, about
// 100 bytes a range), held by the survey in one array and lent to each ceres::Problem.
template <int D>
class TagRangeResidual final : public ceres::SizedCostFunction<1, D, D> {
 public:
  TagRangeResidual(double range, double dz2) : range_(range), dz2_(dz2) {}
  // r = range - sqrt(|p - a|^2 + dz^2); dr/da = (p - a) / rho, dr/dp = -(p - a) / rho.
  bool Evaluate(double const* const* parameters, double* residual, double** jacobians) const override {
    const double* anchor = parameters[0];
    const double* position = parameters[1];
    double diff[D];
    double s = dz2_ + 1e-12;  // 1e-12: a finite derivative even at the anchor
    for (int k = 0; k < D; ++k) {
      diff[k] = position[k] - anchor[k];
      s += diff[k] * diff[k];
    }
    const double rho = std::sqrt(s);
    residual[0] = range_ - rho;
    if (jacobians) {
      for (int k = 0; k < D; ++k) {
        if (jacobians[0]) jacobians[0][k] = diff[k] / rho;
        if (jacobians[1]) jacobians[1][k] = -diff[k] / rho;
      }
    }
    return true;
  }

 private:
  double range_, dz2_;
};

template <int D>
class AnchorRangeResidual final : public ceres::SizedCostFunction<1, D, D> {
 public:
  explicit AnchorRangeResidual(double range) : range_(range) {}
  bool Evaluate(double const* const* parameters, double* residual, double** jacobians) const override {
    double diff[D];
    double s = 1e-12;
    for (int k = 0; k < D; ++k) {
      diff[k] = parameters[0][k] - parameters[1][k];
      s += diff[k] * diff[k];
    }
    const double rho = std::sqrt(s);
    residual[0] = range_ - rho;
    if (jacobians) {
      for (int k = 0; k < D; ++k) {
        if (jacobians[0]) jacobians[0][k] = -diff[k] / rho;
        if (jacobians[1]) jacobians[1][k] = diff[k] / rho;
      }
    }
    return true;
  }

 private:
  double range_;
};

// Stops a solve when the caller's cancel flag is set (Ctrl-C in the Python package).
class CancelCallback final : public ceres::IterationCallback {
 public:
  explicit CancelCallback(const SurveyOptions& options) : options_(options) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    return options_.cancelled() ? ceres::SOLVER_ABORT : ceres::SOLVER_CONTINUE;
  }

 private:
  const SurveyOptions& options_;
};

// The residuals (one object per range, in the order build() adds them, lent to every problem)
// and the loss they share; the problems own neither. (Deques: cost functions neither copy nor
// move, and a deque never moves its elements.)
struct CeresSurvey {
  const SurveyProblem& problem;
  const SurveyLayout& layout;
  const SurveyOptions& options;
  std::unique_ptr<ceres::LossFunction> loss;
  std::deque<TagRangeResidual<2>> tag_costs2;
  std::deque<TagRangeResidual<3>> tag_costs3;
  std::deque<AnchorRangeResidual<2>> anchor_costs2;
  std::deque<AnchorRangeResidual<3>> anchor_costs3;

  CeresSurvey(const SurveyProblem& p, const SurveyLayout& l, double dz, const SurveyOptions& o)
      : problem(p), layout(l), options(o) {
    loss.reset(options.loss == SurveyLoss::huber
                   ? static_cast<ceres::LossFunction*>(new ceres::HuberLoss(options.loss_scale))
                   : static_cast<ceres::LossFunction*>(new ceres::CauchyLoss(options.loss_scale)));
    const int m = problem.position_count;
    for (int k = 0; k < m; ++k) {
      if (!layout.included[k]) continue;
      for (int i = layout.position_begin[k]; i < layout.position_begin[k + 1]; ++i) {
        const SurveyRange& r = problem.ranges[layout.by_position[i]];
        if (layout.d == 2)
          tag_costs2.emplace_back(r.range, dz * dz);
        else
          tag_costs3.emplace_back(r.range, 0.0);
      }
    }
    for (const AnchorToAnchorRange& r : problem.anchor_ranges) {
      if (layout.d == 2)
        anchor_costs2.emplace_back(r.range);
      else
        anchor_costs3.emplace_back(r.range);
    }
  }

  void build(SurveyStart& s, ceres::Problem& cp) {
    const int d = layout.d, m = problem.position_count;
    std::size_t next = 0;
    for (int k = 0; k < m; ++k) {
      if (!layout.included[k]) continue;
      if (options.cancelled()) return;  // building 10^5 residual blocks takes a while
      double* position = s.positions.data() + static_cast<std::size_t>(k) * d;
      for (int i = layout.position_begin[k]; i < layout.position_begin[k + 1]; ++i, ++next) {
        const SurveyRange& r = problem.ranges[layout.by_position[i]];
        double* anchor = s.anchors.data() + static_cast<std::size_t>(r.anchor) * d;
        ceres::CostFunction* cost =
            d == 2 ? static_cast<ceres::CostFunction*>(&tag_costs2[next]) : &tag_costs3[next];
        cp.AddResidualBlock(cost, loss.get(), anchor, position);
      }
    }
    for (std::size_t i = 0; i < problem.anchor_ranges.size(); ++i) {
      const AnchorToAnchorRange& r = problem.anchor_ranges[i];
      double* a = s.anchors.data() + static_cast<std::size_t>(r.first) * d;
      double* b = s.anchors.data() + static_cast<std::size_t>(r.second) * d;
      ceres::CostFunction* cost =
          d == 2 ? static_cast<ceres::CostFunction*>(&anchor_costs2[i]) : &anchor_costs3[i];
      cp.AddResidualBlock(cost, loss.get(), a, b);
    }
    // Gauge: anchor 0 fixed, anchor 1 only along x, (3-D) anchor 2 only in z = 0.
    cp.SetParameterBlockConstant(s.anchors.data());
    cp.SetManifold(s.anchors.data() + d,
                   d == 2 ? new ceres::SubsetManifold(2, {1}) : new ceres::SubsetManifold(3, {1, 2}));
    if (d == 3) cp.SetManifold(s.anchors.data() + 2 * d, new ceres::SubsetManifold(3, {2}));
  }

  // anchors_held: only the tag positions move (each on its own: a cheap solve).
  void solve(SurveyStart& s, int iterations, bool anchors_held) {
    const int d = layout.d, p = problem.anchor_count, m = problem.position_count;
    ceres::Problem::Options problem_options;
    problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem cp(problem_options);
    build(s, cp);
    if (anchors_held)
      for (int j = 0; j < p; ++j)
        cp.SetParameterBlockConstant(s.anchors.data() + static_cast<std::size_t>(j) * d);
    if (options.cancelled()) return;
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_SCHUR;
    auto* ordering = new ceres::ParameterBlockOrdering;
    for (int k = 0; k < m; ++k)
      if (layout.included[k])
        ordering->AddElementToGroup(s.positions.data() + static_cast<std::size_t>(k) * d, 0);
    for (int j = 0; j < p; ++j)
      ordering->AddElementToGroup(s.anchors.data() + static_cast<std::size_t>(j) * d, 1);
    so.linear_solver_ordering.reset(ordering);
    so.max_num_iterations = iterations;
    so.num_threads = 1;  // same bytes whatever the machine
    so.function_tolerance = options.function_tolerance;
    so.gradient_tolerance = options.gradient_tolerance;
    so.parameter_tolerance = options.parameter_tolerance;
    so.logging_type = ceres::SILENT;
    CancelCallback cancel_callback(options);
    if (options.cancel) so.callbacks.push_back(&cancel_callback);
    ceres::Solver::Summary summary;
    ceres::Solve(so, &cp, &summary);
    s.cost = summary.final_cost;
    s.iterations = static_cast<int>(summary.iterations.size()) - 1;
    s.converged = summary.termination_type == ceres::CONVERGENCE;
    s.message = summary.message;
  }
};

}  // namespace

bool survey_has_ceres() { return true; }

SurveyStartSolver make_ceres_survey_solver(const SurveyProblem& problem, const SurveyLayout& layout,
                                           double dz, const SurveyOptions& options) {
  auto survey = std::make_shared<CeresSurvey>(problem, layout, dz, options);
  return [survey](SurveyStart& s, int iterations, bool anchors_held) {
    survey->solve(s, iterations, anchors_held);
  };
}

}  // namespace dcoupling::detail
