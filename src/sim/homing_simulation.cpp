#include "dcoupling/sim/homing_simulation.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "dcoupling/core/random.hpp"
#include "dcoupling/sim/integrator.hpp"

namespace dcoupling {
namespace {

// Everything one agent needs during the loop, sized before it starts.
struct AgentWorkspace {
  Eigen::VectorXd x, previous, distances, estimate, recorded_estimate;
  IntegratorWorkspace<Eigen::VectorXd> integrator;
  Rng rng;
  bool active = true;
};

void check_sizes(const HomingProblem& problem, const std::vector<HomingAgent>& agents) {
  const int n = problem.estimator.dimension();
  if (problem.true_anchors.rows() != n || problem.true_anchors.cols() != problem.estimator.anchor_count())
    throw std::invalid_argument("true anchors: expected " + std::to_string(n) + "x" +
                                std::to_string(problem.estimator.anchor_count()) + ", got " +
                                std::to_string(problem.true_anchors.rows()) + "x" +
                                std::to_string(problem.true_anchors.cols()));
  problem.controller.validate(n);
  std::string why;
  if (!problem.noise.is_valid(&why)) throw std::invalid_argument("noise: " + why);
  if (agents.empty()) throw std::invalid_argument("agents: expected at least one agent, got none");
  for (std::size_t k = 0; k < agents.size(); ++k) {
    const auto& a = agents[k];
    if (a.start.size() != n || a.target.size() != n || a.equilibrium.size() != n)
      throw std::invalid_argument("agents[" + std::to_string(k) + "]: expected start, target and equilibrium of " +
                                  std::to_string(n) + " coordinates");
  }
}

}  // namespace

HomingResult simulate_homing(const HomingProblem& problem, const std::vector<HomingAgent>& agents,
                             const SimulationOptions& options, std::uint64_t seed, HomingObserver* observer) {
  std::string why;
  if (!options.is_valid(&why)) throw std::invalid_argument("simulation: " + why);
  check_sizes(problem, agents);
  const int n = problem.estimator.dimension();
  const int p = problem.estimator.anchor_count();
  const std::int64_t total_steps = options.step_count();

  std::vector<AgentWorkspace> work;
  work.reserve(agents.size());
  HomingResult result;
  result.agents.resize(agents.size());
  for (std::size_t k = 0; k < agents.size(); ++k) {
    AgentWorkspace ws{agents[k].start, Eigen::VectorXd(n), Eigen::VectorXd(p), Eigen::VectorXd(n),
                      Eigen::VectorXd(n), {}, Rng(seed, {k}), true};
    ws.integrator.resize_like(ws.x);
    work.push_back(std::move(ws));
  }

  std::vector<std::size_t> pending_final;
  pending_final.reserve(agents.size());
  auto lyapunov = [&](std::size_t k, const Eigen::VectorXd& x) { return (x - agents[k].equilibrium).squaredNorm(); };
  auto sample_estimate = [&](AgentWorkspace& ws, const Eigen::VectorXd& x) {
    measure_distances(problem.true_anchors, x, problem.noise, ws.rng, ws.distances);
    problem.estimator.estimate(ws.distances, ws.estimate);
  };
  auto finish = [&](std::size_t k, RunStatus status, std::int64_t steps, const Eigen::VectorXd& final_x) {
    auto& ws = work[k];
    ws.active = false;
    auto& out = result.agents[k];
    out.status = status;
    out.steps = steps;
    out.time = static_cast<double>(steps) * options.dt;
    out.final_position = final_x;
    out.final_V = lyapunov(k, final_x);
    if (observer) pending_final.push_back(k);  // emitted after this step's samples: rows stay in time order
  };
  auto emit_finals = [&] {
    for (const std::size_t k : pending_final) {
      auto& ws = work[k];
      const auto& out = result.agents[k];
      sample_estimate(ws, out.final_position);
      observer->on_sample(out.time, static_cast<int>(k), out.final_position, ws.estimate, out.final_V);
    }
    pending_final.clear();
  };

  std::size_t active = agents.size();
  for (std::size_t k = 0; k < agents.size(); ++k) {
    if (lyapunov(k, work[k].x) < options.converged_below) {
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
    for (std::size_t k = 0; k < agents.size(); ++k) {
      AgentWorkspace& ws = work[k];
      if (!ws.active) continue;
      const Eigen::VectorXd& target = agents[k].target;
      auto derivative = [&](const Eigen::VectorXd& x, Eigen::VectorXd& dx, int stage) {
        sample_estimate(ws, x);
        if (stage == 0) ws.recorded_estimate = ws.estimate;
        problem.controller.command(ws.estimate, target, dx);
      };
      ws.previous = ws.x;
      integrate_step(options.integrator, derivative, ws.x, options.dt, ws.integrator);
      if (record)
        observer->on_sample(t, static_cast<int>(k), ws.previous, ws.recorded_estimate, lyapunov(k, ws.previous));

      const std::int64_t done = step + 1;
      if (!ws.x.allFinite() || !std::isfinite(lyapunov(k, ws.x))) {
        finish(k, RunStatus::diverged, step, ws.previous);
      } else if (ws.x.norm() > options.diverged_above) {
        finish(k, RunStatus::diverged, done, ws.x);
      } else if (lyapunov(k, ws.x) < options.converged_below) {
        finish(k, RunStatus::converged, done, ws.x);
      } else if (done == total_steps) {
        finish(k, RunStatus::max_time, done, ws.x);
      }
      if (!ws.active) --active;
    }
    if (observer) emit_finals();
  }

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
