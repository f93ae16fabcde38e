#include "dcoupling/sim/formation_simulation.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"
#include "dcoupling/sim/integrator.hpp"
#include "dcoupling/sim/schedule.hpp"

namespace dcoupling {
namespace {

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

// The law-specific part: fills the command U from the ranging points X; `stage` 0 is the
// evaluation at t.
class DistanceCoupledDynamics {
 public:
  DistanceCoupledDynamics(const DistanceCoupledFormation& law, const FormationProblem& problem,
                          GroupWorkspace& ws)
      : law_(&law),
        noise_(problem.noise),
        exact_(problem.exact_fast_path && problem.noise.is_ideal()),
        ws_(ws) {
    // formation_schedule: every shape's law, and with dropouts its subset estimator, ready
    // before the loop; a switch only moves the pointers.
    laws_.push_back(&law);
    for (const auto& phase : problem.schedule)
      laws_.push_back(&std::get<DistanceCoupledFormation>(phase.controller));
    if (noise_.dropout > 0.0) {
      // Dropouts: each agent estimates from the ranges that arrived, or holds (see
      // measured_formation_estimates); before a first estimate it holds x̃_k = x_eq,k (u_k = 0).
      const auto& prepared = problem.subset_estimators;
      if (prepared.size() == std::max<std::size_t>(problem.schedule.size(), 1)) {
        // Built once by prepare_subset_estimators: laws_[0] is the first shape's, laws_[i + 1] shape i's.
        subsets_.push_back(&prepared.front());
        for (std::size_t i = 0; i < problem.schedule.size(); ++i) subsets_.push_back(&prepared[i]);
      } else {
        built_here_.reserve(laws_.size());  // no reallocation: subsets_ points into it
        for (const auto* l : laws_) subsets_.push_back(&built_here_.emplace_back(l->estimator()));
      }
      subset_ws_.emplace(law.dimension(), law.agent_count());
      ws_.estimates = law.target();
    }
  }
  static constexpr bool has_estimates = true;

  /// Shape `shape` of problem.schedule is in force from now on.
  void switch_to(std::size_t shape) {
    law_ = laws_[shape + 1];
    subset_index_ = subsets_.empty() ? 0 : shape + 1;
  }
  void estimate(const Eigen::MatrixXd& x) {
    if (exact_)
      law_->estimate_exact(x, ws_.formation, ws_.estimates);
    else if (!subsets_.empty())
      measured_formation_estimates(*law_, *subsets_[subset_index_], x, noise_, ws_.rngs.data(), ws_.formation,
                                   *subset_ws_, ws_.estimates);
    else
      measured_formation_estimates(*law_, x, noise_, ws_.rngs.data(), ws_.formation, ws_.estimates);
  }
  void operator()(const Eigen::MatrixXd& x, Eigen::MatrixXd& dx, int stage) {
    estimate(x);
    if (stage == 0) ws_.recorded_estimates = ws_.estimates;
    law_->command(ws_.estimates, dx);
  }

 private:
  const DistanceCoupledFormation* law_;
  const NoiseModel& noise_;
  bool exact_;
  GroupWorkspace& ws_;
  std::vector<const DistanceCoupledFormation*> laws_;  ///< the law given, then each scheduled shape's
  std::vector<RangeSubsetEstimator> built_here_;       ///< when the problem has none prepared
  std::vector<const RangeSubsetEstimator*> subsets_;   ///< laws_[i]'s
  std::size_t subset_index_ = 0;
  std::optional<RangeSubsetWorkspace> subset_ws_;
};

class GradientDynamics {
 public:
  GradientDynamics(const GradientFormation& law, const FormationProblem& problem, GroupWorkspace& ws)
      : law_(&law), noise_(problem.noise), ws_(ws) {
    for (const auto& phase : problem.schedule)
      laws_.push_back(&std::get<GradientFormation>(phase.controller));
  }
  static constexpr bool has_estimates = false;

  void switch_to(std::size_t shape) { law_ = laws_[shape]; }
  void estimate(const Eigen::MatrixXd&) {}
  void operator()(const Eigen::MatrixXd& x, Eigen::MatrixXd& dx, int /*stage*/) {
    if (noise_.is_ideal()) {
      law_->command(x, dx);
      return;
    }
    // A dropped range is NaN: agent_command leaves that edge's term out for this sample.
    for (Eigen::Index k = 0; k < x.cols(); ++k) {
      measure_agent_distances(x, k, noise_, ws_.rngs[static_cast<std::size_t>(k)], ws_.formation.distances);
      law_->agent_command(x, static_cast<int>(k), ws_.formation.distances, dx.col(k));
    }
  }

 private:
  const GradientFormation* law_;
  std::vector<const GradientFormation*> laws_;  ///< each scheduled shape's
  const NoiseModel& noise_;
  GroupWorkspace& ws_;
};

// `dcoupling plant`: the law's estimator and controller on the other end of a link. The ranges
// come from the draws of DistanceCoupledDynamics' measured path (measure_agent_distances, lost
// ones NaN), so a controller that answers as the law does gives the same trajectory.
class LinkedDynamics {
 public:
  LinkedDynamics(FormationControlLink& link, const FormationProblem& problem, GroupWorkspace& ws)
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

template <class Law>
FormationResult run(Law law, const FormationProblem& problem, const Eigen::MatrixXd& start_state,
                    const SimulationOptions& options, std::uint64_t seed, GroupWorkspace& ws,
                    FormationObserver* observer) {
  const AgentModel& model = problem.model;
  const std::int64_t total_steps = options.step_count();
  const Eigen::Index m = start_state.cols();
  // The paper's unsaturated single integrator: state = ranging points, x' = U.
  const bool plain = model.is_single_integrator() && !model.saturates();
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
    problem.safety->validate(model, n, options.dt);
    safety.emplace(*problem.safety, model, problem.noise, n, static_cast<int>(m), seed);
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
    if (model.dynamics == AgentDynamics::double_integrator)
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
    observer->on_sample(t, positions, Law::has_estimates ? &estimates : nullptr, w);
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
      const Eigen::MatrixXd& known = Law::has_estimates ? ws.recorded_estimates : ws.positions;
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
      if (model.dynamics == AgentDynamics::double_integrator)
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

}  // namespace

void FormationProblem::prepare_subset_estimators() {
  subset_estimators.clear();
  if (!(noise.dropout > 0.0) || !std::holds_alternative<DistanceCoupledFormation>(controller)) return;
  if (schedule.empty()) {
    subset_estimators.emplace_back(std::get<DistanceCoupledFormation>(controller).estimator());
    return;
  }
  subset_estimators.reserve(schedule.size());
  for (const auto& phase : schedule)
    if (const auto* law = std::get_if<DistanceCoupledFormation>(&phase.controller))
      subset_estimators.emplace_back(law->estimator());
}

const Eigen::MatrixXd& FormationProblem::target() const {
  return std::visit([](const auto& law) -> const Eigen::MatrixXd& { return law.target(); }, controller);
}

const Eigen::MatrixXd& FormationProblem::target_in_force(int shape) const {
  if (schedule.empty()) return target();
  return std::visit([](const auto& law) -> const Eigen::MatrixXd& { return law.target(); },
                    schedule.at(static_cast<std::size_t>(shape)).controller);
}

void measured_formation_estimates(const DistanceCoupledFormation& formation, const Eigen::MatrixXd& positions,
                                  const NoiseModel& noise, Rng* rngs, FormationWorkspace& ws,
                                  Eigen::MatrixXd& estimates_out) noexcept {
  DCOUPLING_CHECK_ARGUMENT_SHAPE(positions, formation.dimension(), formation.agent_count());
  DCOUPLING_CHECK_ARGUMENT_SHAPE(estimates_out, formation.dimension(), formation.agent_count());
  const Eigen::Index m = positions.cols();
  Eigen::Index k = 0;
  // Uniform noise for 8 agents at a time, their generators side by side in SIMD lanes (the
  // draws of one generator are a chain; 8 chains run in the time of one): the same bits.
  if (noise.kind == NoiseModel::Kind::uniform && !noise.is_exact() && uniform_noise_lanes_available() &&
      ws.noise_lanes.size() >= 8 * (m - 1)) {
    for (; k + 8 <= m; k += 8) {
      draw_uniform_noise_lanes(rngs + k, -noise.magnitude, noise.magnitude, ws.noise_lanes.data(), m - 1);
      for (Eigen::Index r = 0; r < 8; ++r) {
        measure_agent_distances_drawn(positions, k + r, noise, rngs[k + r], ws.noise_lanes.data() + r, 8,
                                      ws.distances);
        formation.estimate_agent(ws.distances, estimates_out.col(k + r));
      }
    }
  }
  for (; k < m; ++k) {
    measure_agent_distances(positions, k, noise, rngs[k], ws.distances);
    formation.estimate_agent(ws.distances, estimates_out.col(k));
  }
}

void measured_formation_estimates(const DistanceCoupledFormation& formation,
                                  const RangeSubsetEstimator& subsets, const Eigen::MatrixXd& positions,
                                  const NoiseModel& noise, Rng* rngs, FormationWorkspace& ws,
                                  RangeSubsetWorkspace& subset_ws, Eigen::MatrixXd& estimates_out) noexcept {
  DCOUPLING_CHECK_ARGUMENT_SHAPE(positions, formation.dimension(), formation.agent_count());
  DCOUPLING_CHECK_ARGUMENT_SHAPE(estimates_out, formation.dimension(), formation.agent_count());
  DCOUPLING_CHECK_ARGUMENT_SIZE(subsets.anchor_count(), formation.agent_count());
  static_cast<void>(formation);  // read by the checks alone (compiled out with NDEBUG)
  // The measurement lists the lost ranges (in subset_ws.missing) and leaves their entries as
  // measured, not NaN: the estimate sums over every entry and takes the listed ones out.
  int* const lost = subset_ws.missing.data();
  for (Eigen::Index k = 0; k < positions.cols(); ++k) {
    const Eigen::Index count =
        measure_agent_distances(positions, k, noise, rngs[k], ws.distances, lost, /*mark_lost=*/false);
    subsets.estimate(ws.distances, std::span<const int>(lost, static_cast<std::size_t>(count)), subset_ws,
                     estimates_out.col(k));  // false: column k held
  }
}

FormationResult simulate_formation(const FormationProblem& problem, const Eigen::MatrixXd& start,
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
    const FormationPhase& phase = problem.schedule[i];
    const std::string key = "formation_schedule[" + std::to_string(i) + "]";
    const auto& shape = problem.target_in_force(static_cast<int>(i));
    if (phase.controller.index() != problem.controller.index() || shape.rows() != n || shape.cols() != m)
      throw InvalidInput(key,
                         "the law of the scenario and " + std::to_string(m) + " agents of " +
                             std::to_string(n) + " coordinates",
                         shape_text(shape));
    if (i == 0 ? phase.t != 0.0 : !(phase.t > problem.schedule[i - 1].t) || !std::isfinite(phase.t))
      throw InvalidInput(key + ".t", i == 0 ? std::string("0") : "a time after the previous",
                         std::to_string(phase.t));
  }

  const AgentModel& model = problem.model;
  model.validate(n);
  if (problem.start_headings.size() != 0 && problem.start_headings.size() != m)
    throw InvalidInput("start.heading", std::to_string(m) + " headings",
                       std::to_string(problem.start_headings.size()));
  if (!problem.start_headings.allFinite()) throw InvalidInput("start.heading", "finite headings");
  Eigen::MatrixXd state(model.state_size(n), m);
  for (int k = 0; k < m; ++k)
    model.initial_state(start.col(k), problem.start_headings.size() ? problem.start_headings[k] : 0.0,
                        state.col(k));

  GroupWorkspace ws(n, m, model.state_size(n), model.state_column_count(n), seed, problem.control.delay);
  if (link && !std::holds_alternative<DistanceCoupledFormation>(problem.controller))
    throw InvalidInput("controller.law", "distance-coupled with a control link",
                       std::string(problem.law_name()));
  FormationResult result = std::visit(
      [&](const auto& law) {
        using Law = std::decay_t<decltype(law)>;
        // With a schedule the first shape's law starts.
        const Law& first =
            problem.schedule.empty() ? law : std::get<Law>(problem.schedule.front().controller);
        if constexpr (std::is_same_v<Law, DistanceCoupledFormation>)
          return link ? run(LinkedDynamics(*link, problem, ws), problem, state, options, seed, ws, observer)
                      : run(DistanceCoupledDynamics(first, problem, ws), problem, state, options, seed, ws,
                            observer);
        else
          return run(GradientDynamics(first, problem, ws), problem, state, options, seed, ws, observer);
      },
      problem.controller);
  ws.aligner.align(result.final_positions, problem.target_in_force(result.shape));
  result.alignment = ws.aligner.alignment();
  result.aligned = result.alignment.apply(result.final_positions);
  return result;
}

}  // namespace dcoupling
