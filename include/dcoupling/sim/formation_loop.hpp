#pragma once
/// The group simulator's loop as a template over the law and the body, so that a law or a body
/// defined outside the library runs through the very loop the library's do (simulate_formation
/// of a BasicFormationProblem<Law, Body>; tests/extension holds such a pair). The library's
/// simulate_formation(FormationProblem) is this loop with each law of FormationLawVariant and
/// AgentModel. What the law and the body must provide: FormationLoopLaw
/// (control/formation_laws.hpp) and AgentBody (control/agent_model.hpp).
///
/// The estimates are the loop's business, not the law's: a law on estimates
/// (EstimateFeedbackLaw) gets X̃ formed through its formation_estimator() by the exact affine
/// path, the measured ranges, or the ranges that arrived (dropouts), switched with the
/// formation_schedule's shapes; a law on ranges (RelativeSensingLaw) gets the positions and
/// each agent's measured ranges.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"
#include "dcoupling/sim/formation_simulation.hpp"
#include "dcoupling/sim/integrator.hpp"
#include "dcoupling/sim/schedule.hpp"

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
        exact_(problem.exact_fast_path && problem.noise.is_ideal()),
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

template <class Dynamics, class Problem>
FormationResult run(Dynamics law, const Problem& problem, const Eigen::MatrixXd& start_state,
                    const SimulationOptions& options, std::uint64_t seed, GroupWorkspace& ws,
                    FormationObserver* observer) {
  const auto& model = problem.model;
  const std::int64_t total_steps = options.step_count();
  const Eigen::Index m = start_state.cols();
  // The paper's unsaturated single integrator: state = ranging points, x' = U.
  const bool plain = model.moves_as_commanded();
  // Sampled data (control.period): the law runs at t = k T only, its command is held
  // (zero-order) until the next sample, and the one applied is that of (k - d) T (0 before).
  const bool sampled = problem.control.sampled();
  const std::int64_t per_period = sampled ? problem.control.steps_per_period(options.dt) : 1;
  const std::int64_t ring = problem.control.delay + 1;
  // Safety: the law's command at t (sampled: the held one) filtered, then held over the step.
  const bool safe = problem.safety.has_value();
  std::optional<SafetyLayer> safety;
  Eigen::MatrixXd safe_nominal, safe_motion;
  std::vector<unsigned char> away;
  if (safe) {
    const int n = static_cast<int>(ws.positions.rows());
    if constexpr (std::is_same_v<std::decay_t<decltype(model)>, AgentModel>) {
      problem.safety->validate(model, n, options.dt);
      safety.emplace(*problem.safety, model, problem.noise, n, static_cast<int>(m), seed);
    } else {
      throw InvalidInput("safety", "one of the library's bodies (the barrier filter knows only those)",
                         "a body defined outside the library");
    }
    safe_nominal = Eigen::MatrixXd::Zero(n, m);
    safe_motion = Eigen::MatrixXd::Zero(n, m);
    away.assign(static_cast<std::size_t>(m), 0);
  }
  auto dynamics = [&](const Eigen::MatrixXd& state, Eigen::MatrixXd& dstate, int stage) {
    if (sampled || safe) {
      if (plain) {
        dstate = ws.held;
        return;
      }
      model.derivatives(state, ws.held, dstate);
      return;
    }
    if (plain) {
      law(state, dstate, stage);
      return;
    }
    // Stage 0 is evaluated at x itself, whose ranging points ws.positions already holds.
    if (stage == 0) {
      law(ws.positions, ws.command, stage);
      model.derivatives(state, ws.command, dstate, ws.headings);
      return;
    }
    model.ranging_points(state, ws.stage_positions, ws.stage_headings);
    law(ws.stage_positions, ws.command, stage);
    model.derivatives(state, ws.command, dstate, ws.stage_headings);
  };
  // W, plus sum_k |v_k| for a double integrator (converged also means stopped), plus, when
  // sampled, sum |u_k| over every command in the ring (the held one and the d queued ones:
  // the rest of the loop's state, analysis/sampled_loop.hpp); sampled, judged at sample
  // instants only (see at_sample_instant).
  auto settle_value = [&](double w, const Eigen::MatrixXd& state) {
    // w >= converged_below already decides (the rest only adds): no square root per agent.
    if (!(w < options.converged_below)) return w;
    if (model.has_speed_state())
      for (Eigen::Index k = 0; k < m; ++k) w += model.speed(state.col(k));
    if (sampled)
      for (Eigen::Index c = 0; c < ws.issued.cols(); ++c) w += ws.issued.col(c).norm();
    return w;
  };
  auto at_sample_instant = [&](std::int64_t done) { return done % per_period == 0; };
  FormationResult result;
  Eigen::MatrixXd x = start_state;
  // formation_schedule: the shape in force and each shape's first step (switching is an index bump).
  std::vector<std::int64_t> switch_steps;
  for (const auto& phase : problem.schedule) switch_steps.push_back(switch_step(phase.t, options.dt));
  std::size_t in_force = 0;
  const std::size_t last_shape = problem.schedule.empty() ? 0 : problem.schedule.size() - 1;
  ws.aligner.set_reference(problem.target_in_force(0));
  auto advance = [&](std::int64_t step) {
    const std::size_t before = in_force;
    while (in_force < last_shape && step >= switch_steps[in_force + 1]) ++in_force;
    if (in_force == before) return;
    law.switch_to(in_force);
    ws.aligner.set_reference(problem.target_in_force(static_cast<int>(in_force)));
  };
  // The ranging points of x itself, into ws.positions (with the unicycle's headings, which
  // the next step's first stage reuses).
  auto points_of_x = [&] {
    if (plain) {
      ws.positions = x;
      return;
    }
    model.ranging_points(x, ws.positions, ws.headings);
  };
  auto error = [&](const Eigen::MatrixXd& positions) {
    return ws.aligner.formation_error_to_reference(positions);
  };
  auto emit = [&](double t, const Eigen::MatrixXd& state, const Eigen::MatrixXd& positions,
                  const Eigen::MatrixXd& estimates, double w) {
    if (ws.columns.rows() > 0) {
      for (Eigen::Index k = 0; k < m; ++k) model.state_columns(state.col(k), ws.columns.col(k));
      observer->on_state_columns(t, ws.columns);
    }
    observer->on_sample(t, positions, Dynamics::has_estimates ? &estimates : nullptr, w);
  };
  bool finished = false;
  auto finish = [&](RunStatus status, std::int64_t steps, const Eigen::MatrixXd& final_state,
                    const Eigen::MatrixXd& final_positions, double w, bool record) {
    finished = true;
    result.shape = static_cast<int>(in_force);
    result.status = status;
    result.steps = steps;
    result.time = static_cast<double>(steps) * options.dt;
    result.final_positions = final_positions;
    result.final_W = w;
    if (observer && record) {
      ws.t = result.time;
      law.estimate(final_positions);
      emit(result.time, final_state, final_positions, ws.estimates, w);
    }
  };

  points_of_x();
  double w = error(ws.positions);
  result.initial_W = w;
  if (in_force == last_shape && settle_value(w, x) < options.converged_below)
    finish(RunStatus::converged, 0, x, ws.positions, w, true);

  for (std::int64_t step = 0; step < total_steps && !finished; ++step) {
    if (options.cancelled()) {
      finish(RunStatus::max_time, step, x, ws.positions, w, true);
      break;
    }
    const double t = static_cast<double>(step) * options.dt;
    ws.t = t;
    const bool record = observer && step % options.record_every == 0;
    if (sampled && step % per_period == 0) {
      const std::int64_t sample = step / per_period;
      law(ws.positions, ws.sampled_command, 0);  // stage 0: records the estimates
      ws.issued.middleCols((sample % ring) * m, m) = ws.sampled_command;
      // computed at (sample - d) T
      (safe ? safe_nominal : ws.held) = ws.issued.middleCols(((sample + 1) % ring) * m, m);
    }
    if (safe) {
      if (!sampled) law(ws.positions, safe_nominal, 0);
      ws.held = safe_nominal;
      if (step == 0) safety->record_start(ws.positions);
      if (record) observer->on_min_distance(t, safety->last_min_distance());
      // What the agents know of each other: the estimates (distance-coupled), or the relative
      // positions the gradient law senses.
      const Eigen::MatrixXd& known = Dynamics::has_estimates ? ws.recorded_estimates : ws.positions;
      safety->filter(x, ws.positions, known, known, nullptr, ws.held);
    }
    // x_k moves to ws.previous and p_k to ws.previous_positions by swapping buffers, not copying.
    ws.previous.swap(x);
    integrate_step(options.integrator, dynamics, ws.previous, x, options.dt, ws.integrator);
    ws.previous_positions.swap(ws.positions);  // after the step: its first stage reads p_k there
    if (model.constrains())
      for (Eigen::Index k = 0; k < m; ++k) model.constrain(x.col(k));
    if (record) emit(t, ws.previous, ws.previous_positions, ws.recorded_estimates, w);

    const std::int64_t done = step + 1;
    if (!x.allFinite()) {
      finish(RunStatus::diverged, step, ws.previous, ws.previous_positions, w, !record);
      continue;
    }
    points_of_x();
    advance(done);  // W from here on is to the shape in force at t + dt
    const double next_w = error(ws.positions);
    if (safe) {
      std::fill(away.begin(), away.end(), static_cast<unsigned char>(!(next_w < options.converged_below)));
      if (model.has_speed_state())
        safe_motion = x.bottomRows(safe_motion.rows());
      else
        safe_motion = ws.held;
      safety->observe(ws.positions, away.data(), safe_motion, options.dt);
    }
    if (!std::isfinite(next_w)) {  // first, so no infinite W is reported
      finish(RunStatus::diverged, step, ws.previous, ws.previous_positions, w, !record);
    } else if (ws.positions.cwiseAbs().maxCoeff() > options.diverged_above) {
      finish(RunStatus::diverged, done, x, ws.positions, next_w, true);
    } else if (in_force == last_shape && at_sample_instant(done) &&
               settle_value(next_w, x) < options.converged_below) {
      finish(RunStatus::converged, done, x, ws.positions, next_w, true);
    } else if (done == total_steps) {
      finish(RunStatus::max_time, done, x, ws.positions, next_w, true);
    }
    w = next_w;
  }
  if (!finished) finish(RunStatus::max_time, 0, x, ws.positions, w, true);  // duration shorter than one step
  if (safe) result.safety = safety->result();
  return result;
}

// The law a scenario's shape holds, as the alternative the loop runs (variant) or itself.
template <class Law>
const Law& shape_law(const FormationLawVariant& controller) {
  return std::get<Law>(controller);
}
template <class Law>
const Law& shape_law(const Law& controller) {
  return controller;
}
template <class F>
decltype(auto) visit_law(const FormationLawVariant& controller, F&& f) {
  return std::visit(std::forward<F>(f), controller);
}
template <FormationLoopLaw Law, class F>
decltype(auto) visit_law(const Law& controller, F&& f) {
  return std::forward<F>(f)(controller);
}
inline bool same_law(const FormationLawVariant& a, const FormationLawVariant& b) {
  return a.index() == b.index();
}
template <FormationLoopLaw Law>
bool same_law(const Law&, const Law&) {
  return true;
}

template <class Problem>
FormationResult simulate_group(const Problem& problem, const Eigen::MatrixXd& start,
                               const SimulationOptions& options, std::uint64_t seed,
                               FormationObserver* observer, FormationControlLink* link) {
  options.validate();
  problem.noise.validate();
  problem.control.validate_for(options.dt);
  const int n = problem.dimension(), m = problem.agent_count();
  if (start.rows() != n || start.cols() != m)
    throw InvalidInput("start",
                       std::to_string(m) + " agents of " + std::to_string(n) + " coordinates (" +
                           std::to_string(n) + "x" + std::to_string(m) + ")",
                       shape_text(start));
  if (!start.allFinite()) throw InvalidInput("start", "finite coordinates");
  for (std::size_t i = 0; i < problem.schedule.size(); ++i) {
    const auto& phase = problem.schedule[i];
    const std::string key = "formation_schedule[" + std::to_string(i) + "]";
    const auto& shape = problem.target_in_force(static_cast<int>(i));
    if (!same_law(phase.controller, problem.controller) || shape.rows() != n || shape.cols() != m)
      throw InvalidInput(key,
                         "the law of the scenario and " + std::to_string(m) + " agents of " +
                             std::to_string(n) + " coordinates",
                         shape_text(shape));
    if (i == 0 ? phase.t != 0.0 : !(phase.t > problem.schedule[i - 1].t) || !std::isfinite(phase.t))
      throw InvalidInput(key + ".t", i == 0 ? std::string("0") : "a time after the previous",
                         std::to_string(phase.t));
  }

  const auto& model = problem.model;
  model.validate(n);
  if (problem.start_headings.size() != 0 && problem.start_headings.size() != m)
    throw InvalidInput("start.heading", std::to_string(m) + " headings",
                       std::to_string(problem.start_headings.size()));
  if (!problem.start_headings.allFinite()) throw InvalidInput("start.heading", "finite headings");
  Eigen::MatrixXd state(model.state_size(n), m);
  for (int k = 0; k < m; ++k)
    model.initial_state(start.col(k), problem.start_headings.size() ? problem.start_headings[k] : 0.0,
                        state.col(k));

  GroupWorkspace ws(n, m, model.state_size(n), static_cast<int>(model.state_column_names(n).size()), seed,
                    problem.control.delay);
  if (link && !problem.has_estimates())
    throw InvalidInput("controller.law", "distance-coupled with a control link",
                       std::string(problem.law_name()));
  FormationResult result = visit_law(problem.controller, [&](const auto& law) {
    using Law = std::decay_t<decltype(law)>;
    // With a schedule the first shape's law starts; a switch to shape i takes shapes[i + 1].
    std::vector<const Law*> shapes;
    shapes.reserve(problem.schedule.size() + 1);
    shapes.push_back(problem.schedule.empty() ? &law : &shape_law<Law>(problem.schedule.front().controller));
    for (const auto& phase : problem.schedule) shapes.push_back(&shape_law<Law>(phase.controller));
    if constexpr (EstimateFeedbackLaw<Law>)
      return link ? run(LinkedDynamics(*link, problem, ws), problem, state, options, seed, ws, observer)
                  : run(EstimateFeedbackDynamics<Law>(std::move(shapes), problem, ws), problem, state,
                        options, seed, ws, observer);
    else
      return run(RelativeSensingDynamics<Law>(std::move(shapes), problem, ws), problem, state, options, seed,
                 ws, observer);
  });
  ws.aligner.align(result.final_positions, problem.target_in_force(result.shape));
  result.alignment = ws.aligner.alignment();
  result.aligned = result.alignment.apply(result.final_positions);
  return result;
}

}  // namespace formation_loop_detail

/// simulate_formation (sim/formation_simulation.hpp) for a law and a body of one's own: the
/// same loop, checks, outputs and allocation-free step. A safety: block needs one of the
/// library's bodies (refused otherwise).
template <FormationLoopLaw Law, AgentBody Body>
FormationResult simulate_formation(const BasicFormationProblem<Law, Body>& problem,
                                   const Eigen::MatrixXd& start, const SimulationOptions& options,
                                   std::uint64_t seed, FormationObserver* observer = nullptr,
                                   FormationControlLink* link = nullptr) {
  return formation_loop_detail::simulate_group(problem, start, options, seed, observer, link);
}

}  // namespace dcoupling
