#include "dcoupling/sim/homing_simulation.hpp"

#include <cmath>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/random.hpp"
#include "dcoupling/estimation/range_subset_estimator.hpp"
#include "dcoupling/sim/integrator.hpp"
#include "dcoupling/sim/schedule.hpp"

namespace dcoupling {
namespace {

// Everything one agent needs during the loop, sized before it starts.
// x and previous are the model's state; point the ranging point of the state at hand.
struct AgentWorkspace {
  Eigen::VectorXd x, previous, distances, estimate, recorded_estimate;
  Eigen::VectorXd point, command, columns, final_state;
  IntegratorWorkspace<Eigen::VectorXd> integrator;
  Rng rng;
  bool active = true;
  RangeSubsetWorkspace subset{1, 1};  ///< dropouts: sized for (n, p) before the loop
  Eigen::MatrixXd issued{};  // sampled data: the commands of the last d + 1 samples, a ring (n x (d + 1))
  // Waypoints: the one in force and the first step of each (precomputed: a switch is an index bump).
  const Eigen::VectorXd* target = nullptr;
  const Eigen::VectorXd* equilibrium = nullptr;
  std::size_t in_force = 0;
  std::vector<std::int64_t> switch_steps{};
  Eigen::VectorXd nominal{};  // safety: the law's command before the filter (held when sampled)
};

void check_sizes(const HomingProblem& problem, const std::vector<HomingAgent>& agents) {
  const int n = problem.estimator.dimension();
  if (problem.true_anchors.rows() != n || problem.true_anchors.cols() != problem.estimator.anchor_count())
    throw InvalidInput(
        "true anchors", std::to_string(n) + "x" + std::to_string(problem.estimator.anchor_count()),
        std::to_string(problem.true_anchors.rows()) + "x" + std::to_string(problem.true_anchors.cols()));
  problem.controller.validate(n);
  problem.model.validate(n);
  problem.noise.validate();
  if (agents.empty()) throw InvalidInput("agents", "at least one agent", "none");
  for (std::size_t k = 0; k < agents.size(); ++k) {
    const auto& a = agents[k];
    if (a.start.size() != n || a.target.size() != n || a.equilibrium.size() != n)
      throw InvalidInput("agents", std::vector<std::size_t>{k},
                         "start, target and equilibrium of " + std::to_string(n) + " coordinates");
    if (!std::isfinite(a.heading))
      throw InvalidInput("agents", std::vector<std::size_t>{k}, "a finite heading");
    for (std::size_t w = 0; w < a.waypoints.size(); ++w) {
      const auto& wp = a.waypoints[w];
      const std::string key = "agents[" + std::to_string(k) + "].waypoints[" + std::to_string(w) + "]";
      if (wp.target.size() != n || wp.equilibrium.size() != n)
        throw InvalidInput(key, "a target and equilibrium of " + std::to_string(n) + " coordinates");
      if (w == 0 ? wp.t != 0.0 : !(wp.t > a.waypoints[w - 1].t) || !std::isfinite(wp.t))
        throw InvalidInput(key + ".t", w == 0 ? std::string("0") : "a time after the previous",
                           std::to_string(wp.t));
    }
  }
}

}  // namespace

void HomingProblem::prepare_subset_estimator() {
  subsets.reset();
  if (noise.dropout > 0.0) subsets.emplace(estimator);
}

HomingResult simulate_homing(const HomingProblem& problem, const std::vector<HomingAgent>& agents,
                             const SimulationOptions& options, std::uint64_t seed, HomingObserver* observer,
                             HomingControlLink* link) {
  options.validate();
  check_sizes(problem, agents);
  problem.control.validate_for(options.dt);
  const int n = problem.estimator.dimension();
  const int p = problem.estimator.anchor_count();
  const std::int64_t total_steps = options.step_count();

  const AgentModel& model = problem.model;
  const int columns = model.state_column_count(n);
  std::vector<AgentWorkspace> work;
  work.reserve(agents.size());
  HomingResult result;
  result.agents.resize(agents.size());
  for (std::size_t k = 0; k < agents.size(); ++k) {
    AgentWorkspace ws{model.initial_state(agents[k].start, agents[k].heading),
                      {},
                      Eigen::VectorXd(p),
                      Eigen::VectorXd(n),
                      Eigen::VectorXd(n),
                      Eigen::VectorXd(n),
                      Eigen::VectorXd(n),
                      Eigen::VectorXd(columns),
                      {},
                      {},
                      Rng(seed, {k}),
                      true};
    ws.target = &agents[k].target;
    ws.equilibrium = &agents[k].equilibrium;
    if (!agents[k].waypoints.empty()) {
      ws.target = &agents[k].waypoints[0].target;
      ws.equilibrium = &agents[k].waypoints[0].equilibrium;
      for (const auto& wp : agents[k].waypoints) ws.switch_steps.push_back(switch_step(wp.t, options.dt));
    }
    ws.previous.resizeLike(ws.x);
    ws.final_state.resizeLike(ws.x);
    ws.integrator.resize_like(ws.x);
    // Dropouts: until a first estimate, the held estimate is the target (command u = 0).
    if (problem.noise.dropout > 0.0) {
      ws.estimate = *ws.target;
      ws.subset = RangeSubsetWorkspace(n, p);
    }
    ws.issued = Eigen::MatrixXd::Zero(n, problem.control.delay + 1);
    if (problem.control.sampled()) ws.command.setZero();
    work.push_back(std::move(ws));
  }

  // Safety: the group's view for the filter, sized once (see HomingProblem::safety).
  const bool safe = problem.safety.has_value();
  const int m = static_cast<int>(agents.size());
  std::optional<SafetyLayer> safety;
  Eigen::MatrixXd safe_states, safe_points, safe_own, safe_known, safe_commands, safe_motion, broadcast;
  std::vector<unsigned char> moving, away;
  std::vector<Rng> broadcast_rngs;
  if (safe) {
    problem.safety->validate(model, n, options.dt);
    safety.emplace(*problem.safety, model, problem.noise, n, m, seed);
    safe_states.resize(model.state_size(n), m);
    safe_points.resize(n, m);
    safe_own.resize(n, m);
    safe_known.resize(n, m);
    safe_commands = Eigen::MatrixXd::Zero(n, m);
    safe_motion = Eigen::MatrixXd::Zero(n, m);
    broadcast.resize(n, m * (problem.control.delay + 1));
    moving.assign(agents.size(), 0);
    away.assign(agents.size(), 0);
    for (int k = 0; k < m; ++k) {
      broadcast_rngs.emplace_back(
          seed, std::initializer_list<std::uint64_t>{kSafetyStream, 1, static_cast<std::uint64_t>(k)});
      work[static_cast<std::size_t>(k)].nominal = Eigen::VectorXd::Zero(n);
      work[static_cast<std::size_t>(k)].command = Eigen::VectorXd::Zero(n);
    }
  }

  std::vector<std::size_t> pending_final;
  pending_final.reserve(agents.size());
  // V = |p - x*|^2 at the ranging point of `state` (left in ws.point), x* of the target in force.
  auto lyapunov = [&](std::size_t, AgentWorkspace& ws, const Eigen::VectorXd& state) {
    model.ranging_point(state, ws.point);
    return (ws.point - *ws.equilibrium).squaredNorm();
  };
  // Waypoints: bump to the last one whose first step is <= step (no allocation).
  auto advance = [&](std::size_t k, AgentWorkspace& ws, std::int64_t step) {
    const auto& waypoints = agents[k].waypoints;
    while (ws.in_force + 1 < waypoints.size() && step >= ws.switch_steps[ws.in_force + 1]) ++ws.in_force;
    if (!waypoints.empty()) {
      ws.target = &waypoints[ws.in_force].target;
      ws.equilibrium = &waypoints[ws.in_force].equilibrium;
    }
  };
  // Convergence counts once the last waypoint is in force (an agent at rest on waypoint 0 still has to move).
  auto last_in_force = [&](std::size_t k, const AgentWorkspace& ws) {
    return ws.in_force + 1 >= agents[k].waypoints.size();
  };
  // Dropouts: the estimate from the ranges that arrived; with too few it is left as it
  // was, so the command (C (x̃ - x_eq)) is the last one: the agent holds it.
  std::optional<RangeSubsetEstimator> built_here;
  const RangeSubsetEstimator* subsets = nullptr;
  if (problem.noise.dropout > 0.0) {
    if (problem.subsets && problem.subsets->anchor_count() == p && problem.subsets->dimension() == n)
      subsets = &*problem.subsets;  // prepared once (prepare_homing)
    else
      subsets = &built_here.emplace(problem.estimator);
  }
  auto sample_estimate = [&](AgentWorkspace& ws, const Eigen::VectorXd& point) {
    if (subsets) {
      const Eigen::Index lost = measure_distances(problem.true_anchors, point, problem.noise, ws.rng,
                                                  ws.distances, ws.subset.missing.data());
      subsets->estimate(ws.distances,
                        std::span<const int>(ws.subset.missing.data(), static_cast<std::size_t>(lost)),
                        ws.subset, ws.estimate);
      return;
    }
    measure_distances(problem.true_anchors, point, problem.noise, ws.rng, ws.distances);
    problem.estimator.estimate(ws.distances, ws.estimate);
  };
  // With a link: the same ranges (the same draws), the estimate and command from the link.
  auto link_exchange = [&](std::size_t k, AgentWorkspace& ws, const Eigen::VectorXd& point, double t,
                           Eigen::VectorXd* command) {
    measure_distances(problem.true_anchors, point, problem.noise, ws.rng, ws.distances);
    link->exchange(t, static_cast<int>(k), ws.distances, ws.estimate, command);
  };
  auto emit_columns = [&](double t, std::size_t k, AgentWorkspace& ws, const Eigen::VectorXd& state) {
    if (columns == 0) return;
    model.state_columns(state, ws.columns);
    observer->on_state_columns(t, static_cast<int>(k), ws.columns);
  };
  auto finish = [&](std::size_t k, RunStatus status, std::int64_t steps, const Eigen::VectorXd& final_state) {
    auto& ws = work[k];
    ws.active = false;
    auto& out = result.agents[k];
    out.status = status;
    out.steps = steps;
    out.time = static_cast<double>(steps) * options.dt;
    advance(k, ws, steps);
    out.waypoint = static_cast<int>(ws.in_force);
    ws.final_state = final_state;
    out.final_V = lyapunov(k, ws, final_state);
    out.final_position = ws.point;
    if (observer) pending_final.push_back(k);  // emitted after this step's samples: rows stay in time order
  };
  auto emit_finals = [&] {
    for (const std::size_t k : pending_final) {
      auto& ws = work[k];
      const auto& out = result.agents[k];
      if (link)
        link_exchange(k, ws, out.final_position, out.time, nullptr);
      else
        sample_estimate(ws, out.final_position);
      emit_columns(out.time, k, ws, ws.final_state);
      observer->on_sample(out.time, static_cast<int>(k), out.final_position, ws.estimate, out.final_V);
    }
    pending_final.clear();
  };
  // Sampled data (control.period): sample and compute at t = k T only, hold (zero-order)
  // until the next sample; the command applied is the one of (k - d) T, 0 before it exists.
  const bool sampled = problem.control.sampled();
  const std::int64_t per_period = sampled ? problem.control.steps_per_period(options.dt) : 1;
  const std::int64_t ring = problem.control.delay + 1;
  // The convergence value on the whole state the loop carries: V, plus |v|^2 for a double
  // integrator (it must also stop), plus |u|^2 of every command in the ring when sampled (the
  // held one and the d queued ones: an agent at x* mid-period still moves on). Sampled, it is
  // judged at sample instants only (`done` steps a whole number of periods), where
  // (x, v, queue) is the lifted loop's state (analysis/sampled_loop.hpp).
  auto settle_value = [&](double V, const AgentWorkspace& ws, const Eigen::VectorXd& state) {
    const double speed = model.speed(state);
    double value = speed == 0.0 ? V : V + speed * speed;
    if (sampled)
      for (Eigen::Index c = 0; c < ws.issued.cols(); ++c) value += ws.issued.col(c).squaredNorm();
    return value;
  };
  auto at_sample_instant = [&](std::int64_t done) { return done % per_period == 0; };

  std::size_t active = agents.size();
  for (std::size_t k = 0; k < agents.size(); ++k) {
    if (last_in_force(k, work[k]) &&
        settle_value(lyapunov(k, work[k], work[k].x), work[k], work[k].x) < options.converged_below) {
      finish(k, RunStatus::converged, 0, work[k].x);
      --active;
    }
  }
  if (observer) emit_finals();

  for (std::int64_t step = 0; step < total_steps && active > 0; ++step) {
    if (options.cancelled()) {
      for (std::size_t k = 0; k < agents.size(); ++k)
        if (work[k].active) finish(k, RunStatus::max_time, step, work[k].x);
      break;
    }
    const double t = static_cast<double>(step) * options.dt;
    const bool record = observer && step % options.record_every == 0;
    if (safe) {
      // Every agent's nominal command at t (sampled: the held one), then the group's filter.
      const bool instant = step % per_period == 0;
      const std::int64_t sample = step / per_period;
      for (std::size_t k = 0; k < agents.size(); ++k) {
        AgentWorkspace& ws = work[k];
        const Eigen::Index c = static_cast<Eigen::Index>(k);
        moving[k] = ws.active ? 1 : 0;
        if (!ws.active) {
          safe_points.col(c) = result.agents[k].final_position;
          safe_commands.col(c).setZero();
          continue;
        }
        advance(k, ws, step);
        model.ranging_point(ws.x, ws.point);
        if (!sampled) {
          sample_estimate(ws, ws.point);
          ws.recorded_estimate = ws.estimate;
          problem.controller.command(ws.estimate, *ws.target, ws.nominal);
        } else if (instant) {
          sample_estimate(ws, ws.point);
          ws.recorded_estimate = ws.estimate;
          problem.controller.command(ws.estimate, *ws.target, ws.issued.col(sample % ring));
          ws.nominal = ws.issued.col((sample + 1) % ring);
        }
        safe_states.col(c) = ws.x;
        safe_points.col(c) = ws.point;
        safe_own.col(c) = ws.estimate;
        safe_commands.col(c) = ws.nominal;
      }
      // Broadcasts at sample instants; received control.delay samples late, or lost (the
      // receivers keep the last one that arrived).
      if (instant) {
        const Eigen::Index slots = problem.control.delay + 1;
        broadcast.middleCols((sample % slots) * m, m) = safe_own;
        if (step == 0)
          for (Eigen::Index slot = 0; slot < slots; ++slot) broadcast.middleCols(slot * m, m) = safe_own;
        const auto arrived = broadcast.middleCols(((sample + 1) % slots) * m, m);
        for (int k = 0; k < m; ++k)
          if (step == 0 || !(problem.noise.dropout > 0.0) ||
              !(broadcast_rngs[static_cast<std::size_t>(k)].uniform01() < problem.noise.dropout))
            safe_known.col(k) = arrived.col(k);
      }
      if (step == 0) safety->record_start(safe_points);
      if (record) observer->on_min_distance(t, safety->last_min_distance());
      safety->filter(safe_states, safe_points, safe_own, safe_known, moving.data(), safe_commands);
      for (std::size_t k = 0; k < agents.size(); ++k)
        if (work[k].active) work[k].command = safe_commands.col(static_cast<Eigen::Index>(k));
    }
    for (std::size_t k = 0; k < agents.size(); ++k) {
      AgentWorkspace& ws = work[k];
      if (!ws.active) continue;
      advance(k, ws, step);
      const Eigen::VectorXd& target = *ws.target;
      if (!safe && sampled && step % per_period == 0) {
        const std::int64_t sample = step / per_period;
        model.ranging_point(ws.x, ws.point);
        if (link) {
          link_exchange(k, ws, ws.point, t, &ws.command);
          ws.issued.col(sample % ring) = ws.command;
        } else {
          sample_estimate(ws, ws.point);
          problem.controller.command(ws.estimate, target, ws.issued.col(sample % ring));
        }
        ws.recorded_estimate = ws.estimate;
        ws.command = ws.issued.col((sample + 1) % ring);  // computed at (sample - d) T
      }
      auto derivative = [&](const Eigen::VectorXd& x, Eigen::VectorXd& dx, int stage) {
        if (sampled || safe) {
          model.derivative(x, ws.command, dx);
          return;
        }
        model.ranging_point(x, ws.point);
        if (link) {
          link_exchange(k, ws, ws.point, t, &ws.command);
          if (stage == 0) ws.recorded_estimate = ws.estimate;
        } else {
          sample_estimate(ws, ws.point);
          if (stage == 0) ws.recorded_estimate = ws.estimate;
          problem.controller.command(ws.estimate, target, ws.command);
        }
        model.derivative(x, ws.command, dx);
      };
      ws.previous = ws.x;
      integrate_step(options.integrator, derivative, ws.x, options.dt, ws.integrator);
      model.constrain(ws.x);
      if (record) {
        const double V = lyapunov(k, ws, ws.previous);
        emit_columns(t, k, ws, ws.previous);
        observer->on_sample(t, static_cast<int>(k), ws.point, ws.recorded_estimate, V);
      }

      const std::int64_t done = step + 1;
      advance(k, ws, done);
      const double V = lyapunov(k, ws, ws.x);
      if (!ws.x.allFinite() || !std::isfinite(V)) {
        finish(k, RunStatus::diverged, step, ws.previous);
      } else if (ws.point.norm() > options.diverged_above) {
        finish(k, RunStatus::diverged, done, ws.x);
      } else if (last_in_force(k, ws) && at_sample_instant(done) &&
                 settle_value(V, ws, ws.x) < options.converged_below) {
        finish(k, RunStatus::converged, done, ws.x);
      } else if (done == total_steps) {
        finish(k, RunStatus::max_time, done, ws.x);
      }
      if (!ws.active) --active;
    }
    if (safe) {
      // The true positions after the step (a finished agent stays where it ended).
      for (std::size_t k = 0; k < agents.size(); ++k) {
        AgentWorkspace& ws = work[k];
        const Eigen::Index c = static_cast<Eigen::Index>(k);
        const Eigen::VectorXd& state = ws.active ? ws.x : ws.final_state;
        model.ranging_point(state, ws.point);
        safe_points.col(c) = ws.point;
        away[k] = (ws.point - *ws.equilibrium).norm() > problem.safety->filter.radius ? 1 : 0;
        if (model.has_speed_state())  // the state's velocity (x, v)
          safe_motion.col(c) = state.tail(n);
        else if (ws.active)
          safe_motion.col(c) = ws.command;
        else
          safe_motion.col(c).setZero();
      }
      safety->observe(safe_points, away.data(), safe_motion, options.dt);
    }
    if (observer) emit_finals();
  }

  if (safe) result.safety = safety->result();
  result.status = RunStatus::converged;
  for (const auto& a : result.agents) {
    result.status = worst(result.status, a.status);
    if (a.steps >= result.steps) {
      result.steps = a.steps;
      result.time = a.time;
    }
  }
  return result;
}

}  // namespace dcoupling
