#pragma once
/// The group simulator's loop as a template over the law and the body, so that a law or a body
/// defined outside the library runs through the very loop the library's do (simulate_formation
/// of a BasicFormationProblem<Law, Body>; tests/extension holds such a pair). The library's
/// simulate_formation(FormationProblem) is this loop with each law of FormationLawVariant and
/// AgentModel. What the law and the body must provide: FormationLoopLaw
/// (control/formation_laws.hpp) and AgentBody (control/agent_body.hpp).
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
#include "dcoupling/sim/formation_dynamics.hpp"
#include "dcoupling/sim/formation_simulation.hpp"
#include "dcoupling/sim/integrator.hpp"
#include "dcoupling/sim/schedule.hpp"

namespace dcoupling {
namespace formation_loop_detail {

// One run of the group: the set-up, then per step the law's command (at sample instants with
// control.period; filtered with safety:), the body's integration step, and the judgement of
// the new state (diverged, converged, out of time). Everything it touches is sized here.
template <class Dynamics, class Problem>
class GroupLoop {
 public:
  GroupLoop(Dynamics& law, const Problem& problem, const Eigen::MatrixXd& start_state,
            const SimulationOptions& options, std::uint64_t seed, GroupWorkspace& ws,
            FormationObserver* observer)
      : law_(law),
        problem_(problem),
        model_(problem.model),
        options_(options),
        ws_(ws),
        observer_(observer),
        total_steps_(options.step_count()),
        m_(start_state.cols()),
        plain_(model_.moves_as_commanded()),
        sampled_(problem.control.sampled()),
        per_period_(sampled_ ? problem.control.steps_per_period(options.dt) : 1),
        ring_(problem.control.delay + 1),
        safe_(problem.safety.has_value()),
        last_shape_(problem.schedule.empty() ? 0 : problem.schedule.size() - 1),
        x_(start_state) {
    if (safe_) prepare_safety(seed);
    // formation_schedule: each shape's first step (switching is an index bump).
    for (const auto& phase : problem.schedule) switch_steps_.push_back(switch_step(phase.t, options.dt));
    ws_.aligner.set_reference(problem.target_in_force(0));
  }

  FormationResult run() {
    points_of_x();
    double w = error(ws_.positions);
    result_.initial_W = w;
    if (in_force_ == last_shape_ && settle_value(w, x_) < options_.converged_below)
      finish(RunStatus::converged, 0, x_, ws_.positions, w, true);
    for (std::int64_t step = 0; step < total_steps_ && !finished_; ++step) {
      if (options_.cancelled()) {
        finish(RunStatus::max_time, step, x_, ws_.positions, w, true);
        break;
      }
      const double t = static_cast<double>(step) * options_.dt;
      ws_.t = t;
      const bool record = observer_ && step % options_.record_every == 0;
      if (sampled_ && step % per_period_ == 0) sample_the_law(step / per_period_);
      if (safe_) filter_the_command(step, t, record);
      integrate();
      if (record) emit(t, ws_.previous, ws_.previous_positions, ws_.recorded_estimates, w);
      w = judge(step, record, w);
    }
    if (!finished_)
      finish(RunStatus::max_time, 0, x_, ws_.positions, w, true);  // duration shorter than one step
    if (safe_) result_.safety = safety_->result();
    return result_;
  }

 private:
  void prepare_safety(std::uint64_t seed) {
    const int n = static_cast<int>(ws_.positions.rows());
    if constexpr (std::is_same_v<std::decay_t<decltype(model_)>, AgentModel>) {
      problem_.safety->validate(model_, n, options_.dt);
      safety_.emplace(*problem_.safety, model_, problem_.noise, n, static_cast<int>(m_), seed);
    } else {
      throw InvalidInput("safety", "one of the library's bodies (the barrier filter knows only those)",
                         "a body defined outside the library");
    }
    safe_nominal_ = Eigen::MatrixXd::Zero(n, m_);
    safe_motion_ = Eigen::MatrixXd::Zero(n, m_);
    away_.assign(static_cast<std::size_t>(m_), 0);
  }

  // Sampled data (control.period): the law runs at t = k T only, its command is held
  // (zero-order) until the next sample, and the one applied is that of (k - d) T (0 before).
  void sample_the_law(std::int64_t sample) {
    law_(ws_.positions, ws_.sampled_command, 0);  // stage 0: records the estimates
    ws_.issued.middleCols((sample % ring_) * m_, m_) = ws_.sampled_command;
    // computed at (sample - d) T
    (safe_ ? safe_nominal_ : ws_.held) = ws_.issued.middleCols(((sample + 1) % ring_) * m_, m_);
  }

  // Safety: the law's command at t (sampled: the held one) filtered, then held over the step.
  void filter_the_command(std::int64_t step, double t, bool record) {
    if (!sampled_) law_(ws_.positions, safe_nominal_, 0);
    ws_.held = safe_nominal_;
    if (step == 0) safety_->record_start(ws_.positions);
    if (record) observer_->on_min_distance(t, safety_->last_min_distance());
    // What the agents know of each other: the estimates (a law on estimates), or the relative
    // positions a law on ranges senses.
    const Eigen::MatrixXd& known = Dynamics::has_estimates ? ws_.recorded_estimates : ws_.positions;
    safety_->filter(x_, ws_.positions, known, known, nullptr, ws_.held);
  }

  // x_k moves to ws.previous and p_k to ws.previous_positions by swapping buffers, not copying.
  void integrate() {
    ws_.previous.swap(x_);
    auto derivative = [this](const Eigen::MatrixXd& state, Eigen::MatrixXd& dstate, int stage) {
      group_derivative(state, dstate, stage);
    };
    integrate_step(options_.integrator, derivative, ws_.previous, x_, options_.dt, ws_.integrator);
    ws_.previous_positions.swap(ws_.positions);  // after the step: its first stage reads p_k there
    if (model_.constrains())
      for (Eigen::Index k = 0; k < m_; ++k) model_.constrain(x_.col(k));
  }

  // The state after step `step` decides: returns W there (the last finite W when it ends diverged).
  double judge(std::int64_t step, bool record, double w) {
    const std::int64_t done = step + 1;
    if (!x_.allFinite()) {
      finish(RunStatus::diverged, step, ws_.previous, ws_.previous_positions, w, !record);
      return w;
    }
    points_of_x();
    advance(done);  // W from here on is to the shape in force at t + dt
    const double next_w = error(ws_.positions);
    if (safe_) observe_safety(next_w);
    if (!std::isfinite(next_w)) {  // first, so no infinite W is reported
      finish(RunStatus::diverged, step, ws_.previous, ws_.previous_positions, w, !record);
    } else if (ws_.positions.cwiseAbs().maxCoeff() > options_.diverged_above) {
      finish(RunStatus::diverged, done, x_, ws_.positions, next_w, true);
    } else if (in_force_ == last_shape_ && done % per_period_ == 0 &&
               settle_value(next_w, x_) < options_.converged_below) {
      // sampled: judged at sample instants only, so a group passing through its shape mid-period goes on
      finish(RunStatus::converged, done, x_, ws_.positions, next_w, true);
    } else if (done == total_steps_) {
      finish(RunStatus::max_time, done, x_, ws_.positions, next_w, true);
    }
    return next_w;
  }

  void observe_safety(double next_w) {
    std::fill(away_.begin(), away_.end(), static_cast<unsigned char>(!(next_w < options_.converged_below)));
    if (model_.has_speed_state())
      safe_motion_ = x_.bottomRows(safe_motion_.rows());
    else
      safe_motion_ = ws_.held;
    safety_->observe(ws_.positions, away_.data(), safe_motion_, options_.dt);
  }

  // state' of the group at an integrator stage: the held command with control.period or
  // safety:, otherwise the law's at the stage's ranging points.
  void group_derivative(const Eigen::MatrixXd& state, Eigen::MatrixXd& dstate, int stage) {
    if (sampled_ || safe_) {
      if (plain_) {
        dstate = ws_.held;
        return;
      }
      model_.derivatives(state, ws_.held, dstate);
      return;
    }
    if (plain_) {  // the paper's unsaturated single integrator: state = ranging points, x' = U
      law_(state, dstate, stage);
      return;
    }
    // Stage 0 is evaluated at x itself, whose ranging points ws.positions already holds.
    if (stage == 0) {
      law_(ws_.positions, ws_.command, stage);
      model_.derivatives(state, ws_.command, dstate, ws_.headings);
      return;
    }
    model_.ranging_points(state, ws_.stage_positions, ws_.stage_headings);
    law_(ws_.stage_positions, ws_.command, stage);
    model_.derivatives(state, ws_.command, dstate, ws_.stage_headings);
  }

  // W, plus sum_k |v_k| for a body with a velocity (converged also means stopped), plus, when
  // sampled, sum |u_k| over every command in the ring (the held one and the d queued ones:
  // the rest of the loop's state, analysis/sampled_loop.hpp).
  double settle_value(double w, const Eigen::MatrixXd& state) const {
    // w >= converged_below already decides (the rest only adds): no square root per agent.
    if (!(w < options_.converged_below)) return w;
    if (model_.has_speed_state())
      for (Eigen::Index k = 0; k < m_; ++k) w += model_.speed(state.col(k));
    if (sampled_)
      for (Eigen::Index c = 0; c < ws_.issued.cols(); ++c) w += ws_.issued.col(c).norm();
    return w;
  }

  void advance(std::int64_t step) {
    const std::size_t before = in_force_;
    while (in_force_ < last_shape_ && step >= switch_steps_[in_force_ + 1]) ++in_force_;
    if (in_force_ == before) return;
    law_.switch_to(in_force_);
    ws_.aligner.set_reference(problem_.target_in_force(static_cast<int>(in_force_)));
  }

  // The ranging points of x itself, into ws.positions (with the unicycle's headings, which
  // the next step's first stage reuses).
  void points_of_x() {
    if (plain_) {
      ws_.positions = x_;
      return;
    }
    model_.ranging_points(x_, ws_.positions, ws_.headings);
  }

  double error(const Eigen::MatrixXd& positions) {
    return ws_.aligner.formation_error_to_reference(positions);
  }

  void emit(double t, const Eigen::MatrixXd& state, const Eigen::MatrixXd& positions,
            const Eigen::MatrixXd& estimates, double w) {
    if (ws_.columns.rows() > 0) {
      for (Eigen::Index k = 0; k < m_; ++k) model_.state_columns(state.col(k), ws_.columns.col(k));
      observer_->on_state_columns(t, ws_.columns);
    }
    observer_->on_sample(t, positions, Dynamics::has_estimates ? &estimates : nullptr, w);
  }

  void finish(RunStatus status, std::int64_t steps, const Eigen::MatrixXd& final_state,
              const Eigen::MatrixXd& final_positions, double w, bool record) {
    finished_ = true;
    result_.shape = static_cast<int>(in_force_);
    result_.status = status;
    result_.steps = steps;
    result_.time = static_cast<double>(steps) * options_.dt;
    result_.final_positions = final_positions;
    result_.final_W = w;
    if (observer_ && record) {
      ws_.t = result_.time;
      law_.estimate(final_positions);
      emit(result_.time, final_state, final_positions, ws_.estimates, w);
    }
  }

  Dynamics& law_;
  const Problem& problem_;
  const decltype(Problem::model)& model_;
  const SimulationOptions& options_;
  GroupWorkspace& ws_;
  FormationObserver* observer_;
  const std::int64_t total_steps_;
  const Eigen::Index m_;
  const bool plain_, sampled_;
  const std::int64_t per_period_, ring_;
  const bool safe_;
  const std::size_t last_shape_;
  Eigen::MatrixXd x_;
  std::optional<SafetyLayer> safety_;
  Eigen::MatrixXd safe_nominal_, safe_motion_;
  std::vector<unsigned char> away_;
  std::vector<std::int64_t> switch_steps_;
  std::size_t in_force_ = 0;  ///< the shape of the schedule in force
  FormationResult result_;
  bool finished_ = false;
};

template <class Dynamics, class Problem>
FormationResult run(Dynamics law, const Problem& problem, const Eigen::MatrixXd& start_state,
                    const SimulationOptions& options, std::uint64_t seed, GroupWorkspace& ws,
                    FormationObserver* observer) {
  return GroupLoop<Dynamics, Problem>(law, problem, start_state, options, seed, ws, observer).run();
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
                       value_text(m) + " agents of " + value_text(n) + " coordinates (" + value_text(n) +
                           "x" + value_text(m) + ")",
                       shape_text(start));
  if (!start.allFinite()) throw InvalidInput("start", "finite coordinates");
  for (std::size_t i = 0; i < problem.schedule.size(); ++i) {
    const auto& phase = problem.schedule[i];
    const std::string key = "formation_schedule[" + value_text(i) + "]";
    const auto& shape = problem.target_in_force(static_cast<int>(i));
    if (!same_law(phase.controller, problem.controller) || shape.rows() != n || shape.cols() != m)
      throw InvalidInput(
          key,
          "the law of the scenario and " + value_text(m) + " agents of " + value_text(n) + " coordinates",
          shape_text(shape));
    if (i == 0 ? phase.t != 0.0 : !(phase.t > problem.schedule[i - 1].t) || !std::isfinite(phase.t))
      throw InvalidInput(key + ".t", i == 0 ? std::string("0") : "a time after the previous",
                         value_text(phase.t));
  }

  const auto& model = problem.model;
  model.validate(n);
  if (problem.start_headings.size() != 0 && problem.start_headings.size() != m)
    throw InvalidInput("start.heading", value_text(m) + " headings",
                       value_text(problem.start_headings.size()));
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
