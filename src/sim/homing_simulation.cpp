#include "dcoupling/sim/homing_simulation.hpp"
#include "dcoupling/core/shape_text.hpp"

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
        "true anchors", value_text(n) + "x" + value_text(problem.estimator.anchor_count()),
        value_text(problem.true_anchors.rows()) + "x" + value_text(problem.true_anchors.cols()));
  problem.controller.validate(n);
  problem.model.validate(n);
  problem.noise.validate();
  if (agents.empty()) throw InvalidInput("agents", "at least one agent", "none");
  for (std::size_t k = 0; k < agents.size(); ++k) {
    const auto& a = agents[k];
    if (a.start.size() != n || a.target.size() != n || a.equilibrium.size() != n)
      throw InvalidInput("agents", std::vector<std::size_t>{k},
                         "start, target and equilibrium of " + value_text(n) + " coordinates");
    if (!std::isfinite(a.heading))
      throw InvalidInput("agents", std::vector<std::size_t>{k}, "a finite heading");
    for (std::size_t w = 0; w < a.waypoints.size(); ++w) {
      const auto& wp = a.waypoints[w];
      const std::string key = "agents[" + value_text(k) + "].waypoints[" + value_text(w) + "]";
      if (wp.target.size() != n || wp.equilibrium.size() != n)
        throw InvalidInput(key, "a target and equilibrium of " + value_text(n) + " coordinates");
      if (w == 0 ? wp.t != 0.0 : !(wp.t > a.waypoints[w - 1].t) || !std::isfinite(wp.t))
        throw InvalidInput(key + ".t", w == 0 ? std::string("0") : "a time after the previous",
                           value_text(wp.t));
    }
  }
}

}  // namespace

void HomingProblem::prepare_subset_estimator() {
  subsets.reset();
  if (noise.dropout > 0.0) subsets.emplace(estimator);
}

namespace {

// One homing run: the agents' workspaces, the group's view for the safety filter and the loop's
// steps. `Body` is the agents' body class: the run visits the body variant once, not at every
// agent call.
template <class Body>
class HomingRun {
 public:
  HomingRun(const HomingProblem& problem, const Body& body, const std::vector<HomingAgent>& agents,
            const SimulationOptions& options, std::uint64_t seed, HomingObserver* observer,
            HomingControlLink* link)
      : problem_(problem),
        body_(body),
        agents_(agents),
        options_(options),
        observer_(observer),
        link_(link),
        n_(problem.estimator.dimension()),
        p_(problem.estimator.anchor_count()),
        m_(static_cast<int>(agents.size())),
        columns_(problem.model.state_column_count(n_)),
        sampled_(problem.control.sampled()),
        safe_(problem.safety.has_value()),
        per_period_(sampled_ ? problem.control.steps_per_period(options.dt) : 1),
        ring_(problem.control.delay + 1) {
    init_agents(seed);
    if (safe_) init_safety(seed);
    pending_final_.reserve(agents.size());
    // Dropouts: the estimate from the ranges that arrived; with too few it is left as it
    // was, so the command (C (x̃ - x_eq)) is the last one: the agent holds it.
    if (problem.noise.dropout > 0.0) {
      if (problem.subsets && problem.subsets->anchor_count() == p_ && problem.subsets->dimension() == n_)
        subsets_ = &*problem.subsets;  // prepared once (prepare_homing)
      else
        subsets_ = &built_here_.emplace(problem.estimator);
    }
  }

  HomingResult run() {
    const std::int64_t total_steps = options_.step_count();
    std::size_t active = agents_.size();
    for (std::size_t k = 0; k < agents_.size(); ++k) {
      AgentWorkspace& ws = work_[k];
      if (last_in_force(k, ws) && settle_value(lyapunov(ws, ws.x), ws, ws.x) < options_.converged_below) {
        finish(k, RunStatus::converged, 0, ws.x);
        --active;
      }
    }
    if (observer_) emit_finals();

    for (std::int64_t step = 0; step < total_steps && active > 0; ++step) {
      if (options_.cancelled()) {
        for (std::size_t k = 0; k < agents_.size(); ++k)
          if (work_[k].active) finish(k, RunStatus::max_time, step, work_[k].x);
        break;
      }
      const double t = static_cast<double>(step) * options_.dt;
      const bool record = observer_ && step % options_.record_every == 0;
      if (safe_) filter_commands(step, t, record);
      for (std::size_t k = 0; k < agents_.size(); ++k) {
        if (!work_[k].active) continue;
        step_agent(k, step, t, record, total_steps);
        if (!work_[k].active) --active;
      }
      if (safe_) observe_safety();
      if (observer_) emit_finals();
    }
    return result();
  }

 private:
  void init_agents(std::uint64_t seed) {
    const AgentModel& model = problem_.model;
    work_.reserve(agents_.size());
    result_.agents.resize(agents_.size());
    for (std::size_t k = 0; k < agents_.size(); ++k) {
      AgentWorkspace ws{model.initial_state(agents_[k].start, agents_[k].heading),
                        {},
                        Eigen::VectorXd(p_),
                        Eigen::VectorXd(n_),
                        Eigen::VectorXd(n_),
                        Eigen::VectorXd(n_),
                        Eigen::VectorXd(n_),
                        Eigen::VectorXd(columns_),
                        {},
                        {},
                        Rng(seed, {k}),
                        true};
      ws.target = &agents_[k].target;
      ws.equilibrium = &agents_[k].equilibrium;
      if (!agents_[k].waypoints.empty()) {
        ws.target = &agents_[k].waypoints[0].target;
        ws.equilibrium = &agents_[k].waypoints[0].equilibrium;
        for (const auto& wp : agents_[k].waypoints) ws.switch_steps.push_back(switch_step(wp.t, options_.dt));
      }
      ws.previous.resizeLike(ws.x);
      ws.final_state.resizeLike(ws.x);
      ws.integrator.resize_like(ws.x);
      // Dropouts: until a first estimate, the held estimate is the target (command u = 0).
      if (problem_.noise.dropout > 0.0) {
        ws.estimate = *ws.target;
        ws.subset = RangeSubsetWorkspace(n_, p_);
      }
      ws.issued = Eigen::MatrixXd::Zero(n_, problem_.control.delay + 1);
      if (sampled_) ws.command.setZero();
      work_.push_back(std::move(ws));
    }
  }

  // Safety: the group's view for the filter, sized once (see HomingProblem::safety).
  void init_safety(std::uint64_t seed) {
    const AgentModel& model = problem_.model;
    problem_.safety->validate(model, n_, options_.dt);
    safety_.emplace(*problem_.safety, model, problem_.noise, n_, m_, seed);
    safe_states_.resize(model.state_size(n_), m_);
    safe_points_.resize(n_, m_);
    safe_own_.resize(n_, m_);
    safe_known_.resize(n_, m_);
    safe_commands_ = Eigen::MatrixXd::Zero(n_, m_);
    safe_motion_ = Eigen::MatrixXd::Zero(n_, m_);
    broadcast_.resize(n_, m_ * (problem_.control.delay + 1));
    moving_.assign(agents_.size(), 0);
    away_.assign(agents_.size(), 0);
    for (int k = 0; k < m_; ++k) {
      broadcast_rngs_.emplace_back(
          seed, std::initializer_list<std::uint64_t>{kSafetyStream, 1, static_cast<std::uint64_t>(k)});
      work_[static_cast<std::size_t>(k)].nominal = Eigen::VectorXd::Zero(n_);
      work_[static_cast<std::size_t>(k)].command = Eigen::VectorXd::Zero(n_);
    }
  }

  // V = |p - x*|^2 at the ranging point of `state` (left in ws.point), x* of the target in force.
  double lyapunov(AgentWorkspace& ws, const Eigen::VectorXd& state) const {
    body_.ranging_point(state, ws.point);
    return (ws.point - *ws.equilibrium).squaredNorm();
  }
  // Waypoints: bump to the last one whose first step is <= step (no allocation).
  void advance(std::size_t k, AgentWorkspace& ws, std::int64_t step) const {
    const auto& waypoints = agents_[k].waypoints;
    while (ws.in_force + 1 < waypoints.size() && step >= ws.switch_steps[ws.in_force + 1]) ++ws.in_force;
    if (!waypoints.empty()) {
      ws.target = &waypoints[ws.in_force].target;
      ws.equilibrium = &waypoints[ws.in_force].equilibrium;
    }
  }
  // Convergence counts once the last waypoint is in force (an agent at rest on waypoint 0 still has to move).
  bool last_in_force(std::size_t k, const AgentWorkspace& ws) const {
    return ws.in_force + 1 >= agents_[k].waypoints.size();
  }
  void sample_estimate(AgentWorkspace& ws, const Eigen::VectorXd& point) const {
    if (subsets_) {
      const Eigen::Index lost = measure_distances(problem_.true_anchors, point, problem_.noise, ws.rng,
                                                  ws.distances, ws.subset.missing.data());
      subsets_->estimate(ws.distances,
                         std::span<const int>(ws.subset.missing.data(), static_cast<std::size_t>(lost)),
                         ws.subset, ws.estimate);
      return;
    }
    measure_distances(problem_.true_anchors, point, problem_.noise, ws.rng, ws.distances);
    problem_.estimator.estimate(ws.distances, ws.estimate);
  }
  // With a link: the same ranges (the same draws), the estimate and command from the link.
  void link_exchange(std::size_t k, AgentWorkspace& ws, const Eigen::VectorXd& point, double t,
                     Eigen::VectorXd* command) const {
    measure_distances(problem_.true_anchors, point, problem_.noise, ws.rng, ws.distances);
    link_->exchange(t, static_cast<int>(k), ws.distances, ws.estimate, command);
  }
  void emit_columns(double t, std::size_t k, AgentWorkspace& ws, const Eigen::VectorXd& state) const {
    if (columns_ == 0) return;
    body_.state_columns(state, ws.columns);
    observer_->on_state_columns(t, static_cast<int>(k), ws.columns);
  }
  void finish(std::size_t k, RunStatus status, std::int64_t steps, const Eigen::VectorXd& final_state) {
    auto& ws = work_[k];
    ws.active = false;
    auto& out = result_.agents[k];
    out.status = status;
    out.steps = steps;
    out.time = static_cast<double>(steps) * options_.dt;
    advance(k, ws, steps);
    out.waypoint = static_cast<int>(ws.in_force);
    ws.final_state = final_state;
    out.final_V = lyapunov(ws, final_state);
    out.final_position = ws.point;
    if (observer_) pending_final_.push_back(k);  // emitted after this step's samples: rows stay in time order
  }
  void emit_finals() {
    for (const std::size_t k : pending_final_) {
      auto& ws = work_[k];
      const auto& out = result_.agents[k];
      if (link_)
        link_exchange(k, ws, out.final_position, out.time, nullptr);
      else
        sample_estimate(ws, out.final_position);
      emit_columns(out.time, k, ws, ws.final_state);
      observer_->on_sample(out.time, static_cast<int>(k), out.final_position, ws.estimate, out.final_V);
    }
    pending_final_.clear();
  }
  // The convergence value on the whole state the loop carries: V, plus |v|^2 for a double
  // integrator (it must also stop), plus |u|^2 of every command in the ring when sampled (the
  // held one and the d queued ones: an agent at x* mid-period still moves on). Sampled, it is
  // judged at sample instants only (`done` steps a whole number of periods), where
  // (x, v, queue) is the lifted loop's state (analysis/sampled_loop.hpp).
  double settle_value(double V, const AgentWorkspace& ws, const Eigen::VectorXd& state) const {
    const double speed = body_.speed(state);
    double value = speed == 0.0 ? V : V + speed * speed;
    if (sampled_)
      for (Eigen::Index c = 0; c < ws.issued.cols(); ++c) value += ws.issued.col(c).squaredNorm();
    return value;
  }

  // Safety: every agent's nominal command at t (sampled: the held one), then the group's filter.
  void filter_commands(std::int64_t step, double t, bool record) {
    const bool instant = step % per_period_ == 0;
    const std::int64_t sample = step / per_period_;
    for (std::size_t k = 0; k < agents_.size(); ++k) {
      AgentWorkspace& ws = work_[k];
      const Eigen::Index c = static_cast<Eigen::Index>(k);
      moving_[k] = ws.active ? 1 : 0;
      if (!ws.active) {
        safe_points_.col(c) = result_.agents[k].final_position;
        safe_commands_.col(c).setZero();
        continue;
      }
      advance(k, ws, step);
      body_.ranging_point(ws.x, ws.point);
      if (!sampled_) {
        sample_estimate(ws, ws.point);
        ws.recorded_estimate = ws.estimate;
        problem_.controller.command(ws.estimate, *ws.target, ws.nominal);
      } else if (instant) {
        sample_estimate(ws, ws.point);
        ws.recorded_estimate = ws.estimate;
        problem_.controller.command(ws.estimate, *ws.target, ws.issued.col(sample % ring_));
        ws.nominal = ws.issued.col((sample + 1) % ring_);
      }
      safe_states_.col(c) = ws.x;
      safe_points_.col(c) = ws.point;
      safe_own_.col(c) = ws.estimate;
      safe_commands_.col(c) = ws.nominal;
    }
    // Broadcasts at sample instants; received control.delay samples late, or lost (the
    // receivers keep the last one that arrived).
    if (instant) {
      const Eigen::Index slots = problem_.control.delay + 1;
      broadcast_.middleCols((sample % slots) * m_, m_) = safe_own_;
      if (step == 0)
        for (Eigen::Index slot = 0; slot < slots; ++slot) broadcast_.middleCols(slot * m_, m_) = safe_own_;
      const auto arrived = broadcast_.middleCols(((sample + 1) % slots) * m_, m_);
      for (int k = 0; k < m_; ++k)
        if (step == 0 || !(problem_.noise.dropout > 0.0) ||
            !(broadcast_rngs_[static_cast<std::size_t>(k)].uniform01() < problem_.noise.dropout))
          safe_known_.col(k) = arrived.col(k);
    }
    if (step == 0) safety_->record_start(safe_points_);
    if (record) observer_->on_min_distance(t, safety_->last_min_distance());
    safety_->filter(safe_states_, safe_points_, safe_own_, safe_known_, moving_.data(), safe_commands_);
    for (std::size_t k = 0; k < agents_.size(); ++k)
      if (work_[k].active) work_[k].command = safe_commands_.col(static_cast<Eigen::Index>(k));
  }

  // Sampled data (control.period): sample and compute at t = k T only, hold (zero-order)
  // until the next sample; the command applied is the one of (k - d) T, 0 before it exists.
  void sample_command(std::size_t k, AgentWorkspace& ws, std::int64_t step, double t) {
    const std::int64_t sample = step / per_period_;
    body_.ranging_point(ws.x, ws.point);
    if (link_) {
      link_exchange(k, ws, ws.point, t, &ws.command);
      ws.issued.col(sample % ring_) = ws.command;
    } else {
      sample_estimate(ws, ws.point);
      problem_.controller.command(ws.estimate, *ws.target, ws.issued.col(sample % ring_));
    }
    ws.recorded_estimate = ws.estimate;
    ws.command = ws.issued.col((sample + 1) % ring_);  // computed at (sample - d) T
  }

  // One step of agent k: its command, the integration, the recorded sample, then its end
  // (diverged, converged, out of time) when it comes.
  void step_agent(std::size_t k, std::int64_t step, double t, bool record, std::int64_t total_steps) {
    AgentWorkspace& ws = work_[k];
    advance(k, ws, step);
    const Eigen::VectorXd& target = *ws.target;
    if (!safe_ && sampled_ && step % per_period_ == 0) sample_command(k, ws, step, t);
    auto derivative = [&](const Eigen::VectorXd& x, Eigen::VectorXd& dx, int stage) {
      if (sampled_ || safe_) {
        body_.derivative(x, ws.command, dx);
        return;
      }
      body_.ranging_point(x, ws.point);
      if (link_) {
        link_exchange(k, ws, ws.point, t, &ws.command);
        if (stage == 0) ws.recorded_estimate = ws.estimate;
      } else {
        sample_estimate(ws, ws.point);
        if (stage == 0) ws.recorded_estimate = ws.estimate;
        problem_.controller.command(ws.estimate, target, ws.command);
      }
      body_.derivative(x, ws.command, dx);
    };
    ws.previous = ws.x;
    integrate_step(options_.integrator, derivative, ws.x, options_.dt, ws.integrator);
    body_.constrain(ws.x);
    if (record) {
      const double V = lyapunov(ws, ws.previous);
      emit_columns(t, k, ws, ws.previous);
      observer_->on_sample(t, static_cast<int>(k), ws.point, ws.recorded_estimate, V);
    }

    const std::int64_t done = step + 1;
    advance(k, ws, done);
    const double V = lyapunov(ws, ws.x);
    if (!ws.x.allFinite() || !std::isfinite(V)) {
      finish(k, RunStatus::diverged, step, ws.previous);
    } else if (ws.point.norm() > options_.diverged_above) {
      finish(k, RunStatus::diverged, done, ws.x);
    } else if (last_in_force(k, ws) && done % per_period_ == 0 &&
               settle_value(V, ws, ws.x) < options_.converged_below) {
      finish(k, RunStatus::converged, done, ws.x);
    } else if (done == total_steps) {
      finish(k, RunStatus::max_time, done, ws.x);
    }
  }

  // Safety: the true positions after the step (a finished agent stays where it ended).
  void observe_safety() {
    for (std::size_t k = 0; k < agents_.size(); ++k) {
      AgentWorkspace& ws = work_[k];
      const Eigen::Index c = static_cast<Eigen::Index>(k);
      const Eigen::VectorXd& state = ws.active ? ws.x : ws.final_state;
      body_.ranging_point(state, ws.point);
      safe_points_.col(c) = ws.point;
      away_[k] = (ws.point - *ws.equilibrium).norm() > problem_.safety->filter.radius ? 1 : 0;
      if (body_.has_speed_state())  // the state's velocity (x, v)
        safe_motion_.col(c) = state.tail(n_);
      else if (ws.active)
        safe_motion_.col(c) = ws.command;
      else
        safe_motion_.col(c).setZero();
    }
    safety_->observe(safe_points_, away_.data(), safe_motion_, options_.dt);
  }

  HomingResult result() {
    if (safe_) result_.safety = safety_->result();
    result_.status = RunStatus::converged;
    for (const auto& a : result_.agents) {
      result_.status = worst(result_.status, a.status);
      if (a.steps >= result_.steps) {
        result_.steps = a.steps;
        result_.time = a.time;
      }
    }
    return std::move(result_);
  }

  const HomingProblem& problem_;
  const Body& body_;
  const std::vector<HomingAgent>& agents_;
  const SimulationOptions& options_;
  HomingObserver* observer_;
  HomingControlLink* link_;
  const int n_, p_, m_, columns_;
  const bool sampled_, safe_;
  const std::int64_t per_period_, ring_;
  std::vector<AgentWorkspace> work_;
  HomingResult result_;
  std::vector<std::size_t> pending_final_;
  std::optional<RangeSubsetEstimator> built_here_;
  const RangeSubsetEstimator* subsets_ = nullptr;
  std::optional<SafetyLayer> safety_;
  Eigen::MatrixXd safe_states_, safe_points_, safe_own_, safe_known_, safe_commands_, safe_motion_,
      broadcast_;
  std::vector<unsigned char> moving_, away_;
  std::vector<Rng> broadcast_rngs_;
};

}  // namespace

HomingResult simulate_homing(const HomingProblem& problem, const std::vector<HomingAgent>& agents,
                             const SimulationOptions& options, std::uint64_t seed, HomingObserver* observer,
                             HomingControlLink* link) {
  options.validate();
  check_sizes(problem, agents);
  problem.control.validate_for(options.dt);
  return std::visit(
      [&](const auto& body) { return HomingRun(problem, body, agents, options, seed, observer, link).run(); },
      problem.model.body);
}

}  // namespace dcoupling
