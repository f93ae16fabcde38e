#pragma once
/// What the group simulator's loop (sim/formation_loop.hpp) steps: its workspace, sized before
/// the loop starts, and the dynamics of each kind of law: on estimates (EstimateFeedbackLaw: X̃
/// by the exact affine path, the measured ranges or the ranges that arrived), on ranges
/// (RelativeSensingLaw), or a controller at the other end of a link (`dcoupling plant`).
#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <vector>

#include "dcoupling/sim/formation_simulation.hpp"
#include "dcoupling/sim/integrator.hpp"

namespace dcoupling {
namespace formation_loop_detail {

// Everything the loop touches, sized before it starts.
// previous is the model's state (s x m); positions are ranging points (n x m).
struct GroupWorkspace {
  GroupWorkspace(int n, int m, int state_rows, int column_rows, std::uint64_t seed, int delay = 0)
      : previous(state_rows, m),
        positions(n, m),
        previous_positions(n, m),
        stage_positions(n, m),
        command(n, m),
        columns(column_rows, m),
        estimates(n, m),
        recorded_estimates(n, m),
        formation(n, m),
        aligner(n, m),
        issued(Eigen::MatrixXd::Zero(n, m * (delay + 1))),
        sampled_command(n, m),
        held(Eigen::MatrixXd::Zero(n, m)),
        headings(2, m),
        stage_headings(2, m) {
    integrator.resize_like(previous);
    rngs.reserve(static_cast<std::size_t>(m));
    for (int k = 0; k < m; ++k)
      rngs.emplace_back(
          seed, std::initializer_list<std::uint64_t>{kFormationNoiseStream, static_cast<std::uint64_t>(k)});
  }
  Eigen::MatrixXd previous, positions, previous_positions, stage_positions, command, columns;
  Eigen::MatrixXd estimates, recorded_estimates;
  IntegratorWorkspace<Eigen::MatrixXd> integrator;
  FormationWorkspace formation;
  KabschAligner aligner;
  std::vector<Rng> rngs;
  // Sampled data: the commands of the last d + 1 samples (a ring of n x m blocks), the one
  // just computed, and the one held over the period.
  Eigen::MatrixXd issued, sampled_command, held;
  Eigen::MatrixXd headings;  // unicycle: (cos θ, sin θ) of the state whose ranging points `positions` holds
  Eigen::MatrixXd stage_headings;  // the same for stage_positions (Runge-Kutta stages)
  double t = 0.0;                  // the step's start time (what a FormationControlLink is told)
};

// A law on estimates: X̃ from the ranges as the noise model draws them, then U = law(X̃);
// `stage` 0 is the evaluation at t (its estimates are the ones recorded).
template <EstimateFeedbackLaw Law>
class EstimateFeedbackDynamics {
 public:
  /// shapes: the law in force at the start, then each scheduled shape's (schedule order).
  template <class Problem>
  EstimateFeedbackDynamics(std::vector<const Law*> shapes, const Problem& problem, GroupWorkspace& ws)
      : laws_(std::move(shapes)),
        law_(laws_.front()),
        noise_(problem.noise),
        exact_(problem.noise.is_ideal()),
        ws_(ws) {
    if (noise_.dropout > 0.0) {
      // Dropouts: each agent estimates from the ranges that arrived, or holds (see
      // measured_formation_estimates); before a first estimate it holds x̃_k = x_eq,k (u_k = 0).
      const auto& prepared = problem.subset_estimators;
      if (prepared_for_these_shapes(prepared)) {
        // Built once by prepare_subset_estimators: laws_[0] is the first shape's, laws_[i + 1] shape i's.
        subsets_.push_back(&prepared.front());
        for (std::size_t i = 0; i < problem.schedule.size(); ++i) subsets_.push_back(&prepared[i]);
      } else {
        built_here_.reserve(laws_.size());  // no reallocation: subsets_ points into it
        for (const auto* l : laws_)
          subsets_.push_back(&built_here_.emplace_back(l->formation_estimator().estimator()));
      }
      subset_ws_.emplace(law_->dimension(), law_->agent_count());
      ws_.estimates = law_->target();
    }
  }
  static constexpr bool has_estimates = true;

  /// Shape `shape` of problem.schedule is in force from now on.
  void switch_to(std::size_t shape) {
    law_ = laws_[shape + 1];
    subset_index_ = subsets_.empty() ? 0 : shape + 1;
  }
  void estimate(const Eigen::MatrixXd& x) {
    const FormationEstimator& estimates = law_->formation_estimator();
    if (exact_)
      estimates.estimate_exact(x, ws_.formation, ws_.estimates);
    else if (!subsets_.empty())
      measured_formation_estimates(estimates, *subsets_[subset_index_], x, noise_, ws_.rngs.data(),
                                   ws_.formation, *subset_ws_, ws_.estimates);
    else
      measured_formation_estimates(estimates, x, noise_, ws_.rngs.data(), ws_.formation, ws_.estimates);
  }
  void operator()(const Eigen::MatrixXd& x, Eigen::MatrixXd& dx, int stage) {
    estimate(x);
    if (stage == 0) ws_.recorded_estimates = ws_.estimates;
    law_->command(ws_.estimates, dx);
  }

 private:
  // problem.subset_estimators as prepare_subset_estimators builds them for these shapes (one per
  // scheduled shape, or the controller's): a set left from before a change of the controller or
  // the schedule is not used, whatever its size.
  bool prepared_for_these_shapes(const std::vector<RangeSubsetEstimator>& prepared) const {
    const std::size_t shapes = laws_.size() == 1 ? 1 : laws_.size() - 1;
    if (prepared.size() != shapes) return false;
    for (std::size_t i = 0; i < shapes; ++i) {
      const DistanceCoupledEstimator& built = prepared[i].full();
      const DistanceCoupledEstimator& wanted =
          laws_[laws_.size() == 1 ? 0 : i + 1]->formation_estimator().estimator();
      if (built.anchors().rows() != wanted.anchors().rows() ||
          built.anchors().cols() != wanted.anchors().cols() || built.anchors() != wanted.anchors() ||
          !(built.pair_set() == wanted.pair_set()))
        return false;
    }
    return true;
  }

  std::vector<const Law*> laws_;  ///< the law in force at the start, then each scheduled shape's
  const Law* law_;
  const NoiseModel& noise_;
  bool exact_;
  GroupWorkspace& ws_;
  std::vector<RangeSubsetEstimator> built_here_;      ///< when the problem has none prepared
  std::vector<const RangeSubsetEstimator*> subsets_;  ///< laws_[i]'s
  std::size_t subset_index_ = 0;
  std::optional<RangeSubsetWorkspace> subset_ws_;
};

// A law on ranges and relative positions: exact ranges give the group command at once, measured
// ones go agent by agent (a dropped range is NaN: agent_command leaves that term out).
template <RelativeSensingLaw Law>
class RelativeSensingDynamics {
 public:
  template <class Problem>
  RelativeSensingDynamics(std::vector<const Law*> shapes, const Problem& problem, GroupWorkspace& ws)
      : laws_(std::move(shapes)), law_(laws_.front()), noise_(problem.noise), ws_(ws) {}
  static constexpr bool has_estimates = false;

  void switch_to(std::size_t shape) { law_ = laws_[shape + 1]; }
  void estimate(const Eigen::MatrixXd&) {}
  void operator()(const Eigen::MatrixXd& x, Eigen::MatrixXd& dx, int /*stage*/) {
    if (noise_.is_ideal()) {
      law_->command(x, dx);
      return;
    }
    for (Eigen::Index k = 0; k < x.cols(); ++k) {
      measure_agent_distances(x, k, noise_, ws_.rngs[static_cast<std::size_t>(k)], ws_.formation.distances);
      law_->agent_command(x, static_cast<int>(k), ws_.formation.distances, dx.col(k));
    }
  }

 private:
  std::vector<const Law*> laws_;  ///< the law in force at the start, then each scheduled shape's
  const Law* law_;
  const NoiseModel& noise_;
  GroupWorkspace& ws_;
};

// `dcoupling plant`: the law's estimator and controller on the other end of a link. The ranges
// come from the draws of EstimateFeedbackDynamics' measured path (measure_agent_distances, lost
// ones NaN), so a controller that answers as the law does gives the same trajectory.
class LinkedDynamics {
 public:
  template <class Problem>
  LinkedDynamics(FormationControlLink& link, const Problem& problem, GroupWorkspace& ws)
      : link_(link),
        noise_(problem.noise),
        ws_(ws),
        ranges_(problem.agent_count()),
        estimate_(problem.dimension()),
        command_(problem.dimension()) {
    ws_.estimates = problem.target_in_force(0);
  }
  static constexpr bool has_estimates = true;

  void switch_to(std::size_t) {}  // the shapes are the controller's business
  void estimate(const Eigen::MatrixXd& x) { exchange(x, nullptr); }
  void operator()(const Eigen::MatrixXd& x, Eigen::MatrixXd& dx, int stage) {
    exchange(x, &dx);
    if (stage == 0) ws_.recorded_estimates = ws_.estimates;
  }

 private:
  void exchange(const Eigen::MatrixXd& x, Eigen::MatrixXd* dx) {
    for (Eigen::Index k = 0; k < x.cols(); ++k) {
      measure_agent_distances(x, k, noise_, ws_.rngs[static_cast<std::size_t>(k)], ranges_);
      link_.exchange(ws_.t, static_cast<int>(k), ranges_, estimate_, dx ? &command_ : nullptr);
      ws_.estimates.col(k) = estimate_;
      if (dx) dx->col(k) = command_;
    }
  }

  FormationControlLink& link_;
  const NoiseModel& noise_;
  GroupWorkspace& ws_;
  Eigen::VectorXd ranges_, estimate_, command_;
};

}  // namespace formation_loop_detail
}  // namespace dcoupling
