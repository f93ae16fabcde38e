#include "dcoupling/runtime/live_controller.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <cmath>
#include <limits>
#include <variant>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/sim/schedule.hpp"

namespace dcoupling::runtime {

const char* to_string(CommandStatus status) {
  switch (status) {
    case CommandStatus::ok: return "ok";
    case CommandStatus::held: return "held";
    case CommandStatus::stale: return "stale";
    case CommandStatus::stopped: return "stopped";
  }
  return "?";
}

namespace {

// The tracker's range deviation from the scenario's noise: sigma, or eps / sqrt(3) for U[-eps, eps].
double noise_sigma(const NoiseModel& noise, double fallback) {
  if (noise.is_exact()) return fallback;
  return noise.kind == NoiseModel::Kind::uniform ? noise.magnitude / std::sqrt(3.0) : noise.magnitude;
}

void check_dt(double dt) {
  if (!(dt > 0.0) || !std::isfinite(dt))
    throw InvalidInput("simulation.dt", "a finite number > 0", value_text(dt));
}

const DistanceCoupledFormation& distance_coupled(const FormationLawVariant& law) {
  if (const auto* dc = std::get_if<DistanceCoupledFormation>(&law)) return *dc;
  // u_k of the gradient law sums (d_kj^2 - d*_kj^2) (x_j - x_k): directions no range carries.
  throw InvalidInput("controller.law",
                     "distance-coupled (the gradient law needs the directions x_j - x_k, not only ranges)",
                     std::string(law_name(law)));
}

}  // namespace

LiveController::LiveController(const PreparedHoming& prepared, LiveOptions options)
    : homing_(&prepared),
      control_(&prepared.problem.control),
      options_(std::move(options)),
      n_(prepared.problem.estimator.dimension()),
      p_(prepared.problem.estimator.anchor_count()) {
  check_dt(options_.dt);
  shapes_.push_back({0, RangeSubsetEstimator(prepared.problem.estimator), prepared.problem.controller, {}});
  if (options_.track) {
    TrackerOptions tracker = options_.tracker;
    tracker.range_sigma =
        options_.range_sigma.value_or(noise_sigma(prepared.problem.noise, tracker.range_sigma));
    // The tracker's anchors are the believed ones, as the estimator's: estimates in the anchor frame.
    tracker_.emplace(prepared.problem.estimator.anchors(), tracker);
  }
  init_agents(static_cast<int>(prepared.agents.size()));
}

LiveController::LiveController(const FormationProblem& formation, LiveOptions options)
    : formation_(&formation), control_(&formation.control), options_(std::move(options)) {
  check_dt(options_.dt);
  // The tracker fits a moving tag to fixed anchors; a formation's "anchors" are the other agents,
  // which move, and the law's stability rests on its affine estimate (eq:formation_control).
  if (options_.track)
    throw InvalidInput("--track", "a homing scenario (a formation's anchors, the other agents, move)");
  auto add_shape = [&](std::int64_t from, const FormationLawVariant& law) {
    const DistanceCoupledFormation& dc = distance_coupled(law);
    Shape shape{from, RangeSubsetEstimator(dc.estimator()), HomingController{dc.gain()}, {}, &dc};
    for (Eigen::Index k = 0; k < dc.target().cols(); ++k) shape.targets.push_back(dc.target().col(k));
    shapes_.push_back(std::move(shape));
  };
  if (formation.schedule.empty())
    add_shape(0, formation.controller);
  else
    for (const auto& phase : formation.schedule)
      add_shape(switch_step(phase.t, options_.dt), phase.controller);
  n_ = formation.dimension();
  p_ = formation.agent_count();
  init_agents(p_);
  estimates_.resize(n_, p_);
  for (int k = 0; k < p_; ++k) estimates_.col(k) = agents_[static_cast<std::size_t>(k)].out.estimate;
  commands_.resize(n_, p_);
}

void LiveController::init_agents(int count) {
  agents_.resize(static_cast<std::size_t>(count));
  for (int k = 0; k < count; ++k) {
    Agent& a = agents_[static_cast<std::size_t>(k)];
    if (homing_) {
      a.spec = &homing_->agents[static_cast<std::size_t>(k)];
      for (const auto& wp : a.spec->waypoints) a.switch_steps.push_back(switch_step(wp.t, options_.dt));
    }
    a.out.agent = k;
    a.out.estimate = target_at(k, 0.0);  // held until a first fix: command 0
    a.out.command = Eigen::VectorXd::Zero(n_);
    a.out.covariance = Eigen::MatrixXd::Zero(n_, n_);
    a.subset = RangeSubsetWorkspace(n_, p_);
    a.measurements.reserve(static_cast<std::size_t>(p_));
  }
}

std::int64_t LiveController::step_of(double t) const {
  return static_cast<std::int64_t>(std::floor(t / options_.dt + 1e-9));
}

int LiveController::shape_at(double t) const {
  if (shapes_.size() == 1) return 0;
  const std::int64_t step = step_of(t);
  std::size_t s = 0;
  while (s + 1 < shapes_.size() && step >= shapes_[s + 1].from_step) ++s;
  return static_cast<int>(s);
}

const Eigen::VectorXd& LiveController::target_at(int agent, double t) const {
  if (formation_)
    return shapes_[static_cast<std::size_t>(shape_at(t))].targets[static_cast<std::size_t>(agent)];
  const Agent& a = agents_[static_cast<std::size_t>(agent)];
  const auto& waypoints = a.spec->waypoints;
  if (waypoints.empty()) return a.spec->target;
  const std::int64_t step = step_of(t);
  std::size_t w = 0;
  while (w + 1 < waypoints.size() && step >= a.switch_steps[w + 1]) ++w;
  return waypoints[w].target;
}

const LiveCommand& LiveController::step(int agent, double t, std::span<const double> ranges) {
  Agent& a = agents_[static_cast<std::size_t>(agent)];
  LiveCommand& out = a.out;
  const Shape& shape = shapes_[static_cast<std::size_t>(shape_at(t))];
  out.t = t;
  out.ranges = 0;
  for (const double r : ranges) out.ranges += !std::isnan(r);
  bool fixed = false;
  if (tracker_) {
    a.measurements.clear();
    for (int i = 0; i < p_; ++i) {
      const double r = ranges[static_cast<std::size_t>(i)];
      // The tracker takes ranges >= 0 only (a noisy range next to an anchor can read below 0).
      if (std::isfinite(r) && r >= 0.0) a.measurements.push_back({i, r});
    }
    const TrackStep s = tracker_->update(a.track, t, a.measurements);
    if (s.status != TrackStatus::waiting) {
      out.estimate = s.filtered.head(n_);
      out.covariance = s.filtered_cov.topLeftCorner(n_, n_);
      out.has_covariance = true;
      fixed = true;
    }
  } else {
    const Eigen::Map<const Eigen::VectorXd> d(ranges.data(), p_);
    fixed = shape.estimator.estimate(d, a.subset, out.estimate);
  }
  a.has_estimate = a.has_estimate || fixed;
  out.status = fixed ? CommandStatus::ok : CommandStatus::held;
  command_of(shape, agent, t, out.estimate, out.command);
  return out;
}

void LiveController::command_of(const Shape& shape, int agent, double t, const Eigen::VectorXd& estimate,
                                Eigen::Ref<Eigen::VectorXd> command_out) const {
  if (shape.law) {
    // The law's own product over the group (O(m n^2)): u_k depends on column k alone.
    estimates_.col(agent) = estimate;
    shape.law->command(estimates_, commands_);
    command_out = commands_.col(agent);
    return;
  }
  shape.controller.command(estimate, target_at(agent, t), command_out);
}

void LiveController::command_at(int agent, double t, Eigen::Ref<Eigen::VectorXd> command_out) const {
  command_of(shapes_[static_cast<std::size_t>(shape_at(t))], agent, t,
             agents_[static_cast<std::size_t>(agent)].out.estimate, command_out);
}

const LiveCommand& LiveController::zero(int agent, double t, CommandStatus status) {
  LiveCommand& out = agents_[static_cast<std::size_t>(agent)].out;
  out.t = t;
  out.ranges = 0;
  out.status = status;
  out.command.setZero();
  return out;
}

}  // namespace dcoupling::runtime
