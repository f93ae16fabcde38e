#include "dcoupling/sim/safety.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "dcoupling/core/invalid_input.hpp"

namespace dcoupling {

namespace {

// The barrier filter's part of each body (docs/theory.md §8), one overload per body
// (control/agent_model.hpp). look_ahead: the double integrator's damping D, whose barrier is on
// q = p + v / κ with w = q' (null: on p and u itself). scale_into_limits: a filtered command
// scaled into the body's limits (a uniform scale keeps every row with b >= 0 met).
const Eigen::MatrixXd* look_ahead(const SingleIntegratorBody&) { return nullptr; }
const Eigen::MatrixXd* look_ahead(const DoubleIntegratorBody& body) { return &body.damping; }
const Eigen::MatrixXd* look_ahead(const UnicycleBody&) { return nullptr; }

template <class U>
void scale_into_limits(const SingleIntegratorBody& body, const Eigen::MatrixXd&, Eigen::Index,
                       U& u) noexcept {
  if (!body.saturates()) return;
  const double speed = u.norm();
  if (speed > body.max_speed) u *= body.max_speed / speed;
}
template <class U>
void scale_into_limits(const DoubleIntegratorBody&, const Eigen::MatrixXd&, Eigen::Index, U&) noexcept {}
template <class U>
void scale_into_limits(const UnicycleBody& body, const Eigen::MatrixXd& states, Eigen::Index k,
                       U& u) noexcept {
  const double c = std::cos(states(2, k)), s = std::sin(states(2, k));
  const double speed = std::abs(c * u[0] + s * u[1]), turn = std::abs(c * u[1] - s * u[0]) / body.offset;
  double scale = 1.0;
  if (speed > body.max_speed) scale = std::min(scale, body.max_speed / speed);
  if (turn > body.max_turn_rate) scale = std::min(scale, body.max_turn_rate / turn);
  u *= scale;
}

}  // namespace

void SafetySettings::validate(const AgentModel& model, int dimension, double dt) const {
  filter.validate(dimension, dt);
  if (!(deadlock_time > 0.0) || !std::isfinite(deadlock_time))
    throw InvalidInput("safety.deadlock.time", "a positive number of seconds", value_text(deadlock_time));
  if (!(deadlock_speed >= 0.0) || !std::isfinite(deadlock_speed))
    throw InvalidInput("safety.deadlock.speed", "a speed >= 0 (m/s)", value_text(deadlock_speed));
  if (std::visit([](const auto& b) { return look_ahead(b) != nullptr; }, model.body) &&
      !model.has_speed_limit())
    throw InvalidInput(
        "safety", "agent_model.max_speed with a double-integrator (the braking margin max_speed / gamma)",
        "no max_speed");
}

double range_error_bound(const NoiseModel& noise) {
  double bound = 0.0;
  if (noise.kind == NoiseModel::Kind::uniform) bound = noise.magnitude;
  if (noise.kind == NoiseModel::Kind::gaussian) bound = 4.0 * noise.magnitude;
  if (noise.outlier_probability > 0.0) bound += noise.outlier_high;
  return bound;
}

double auto_margin(const NoiseModel& noise, const Eigen::MatrixXd& weights, double largest_range) {
  const double delta = range_error_bound(noise);
  if (weights.size() == 0 || delta == 0.0) return 0.5 * delta;
  const double norm = Eigen::JacobiSVD<Eigen::MatrixXd>(weights).singularValues()[0];
  const double p = static_cast<double>(weights.cols());
  return 0.5 * delta + norm * std::sqrt(p) * (2.0 * largest_range * delta + delta * delta);
}

double ranging_speed_bound(const AgentModel& model) { return model.ranging_speed_bound(); }

double broadcast_delay_margin(const AgentModel& model, const SampledControl& control) {
  const double speed = ranging_speed_bound(model);
  if (!control.sampled() || !std::isfinite(speed)) return 0.0;
  return speed * (control.delay + 1) * control.period;
}

double frame_margin(const AgentModel& model, double gamma) {
  const double speed = ranging_speed_bound(model);
  if (!std::isfinite(speed)) return 0.0;
  // ε V / (2 γ) with V = 2 v_max: the pairs' relative speed.
  return kFrameDirectionError * speed / gamma;
}

SafetyLayer::SafetyLayer(const SafetySettings& settings, const AgentModel& model, const NoiseModel& noise,
                         int dimension, int agents, std::uint64_t seed)
    : settings_(settings),
      options_(settings.filter),
      model_(model),
      noise_(noise),
      n_(dimension),
      m_(agents),
      kappa_(settings.filter.gamma),
      true_grid_(dimension, agents),
      own_(dimension, agents),
      known_(dimension, agents),
      nominal_(dimension, agents),
      velocities_(Eigen::MatrixXd::Zero(dimension, agents)),
      average_motion_(Eigen::MatrixXd::Zero(dimension, agents)),
      collided_(static_cast<std::size_t>(agents) * static_cast<std::size_t>(std::max(agents - 1, 0)) / 2),
      exited_(static_cast<std::size_t>(agents)),
      deadlocked_(static_cast<std::size_t>(agents)),
      stopped_for_(static_cast<std::size_t>(agents)),
      sidestep_left_(static_cast<std::size_t>(agents)),
      index_(static_cast<std::size_t>(settings.filter.neighbours)),
      d2_(static_cast<std::size_t>(settings.filter.neighbours)),
      min_distance_(std::numeric_limits<double>::infinity()),
      last_min_distance_(std::numeric_limits<double>::infinity()) {
  settings.validate(model, dimension, 0.0);
  if (std::visit([](const auto& b) { return look_ahead(b) != nullptr; }, model.body))
    options_.body_margin = model.max_speed() / kappa_;
  ws_ = BarrierWorkspace(dimension, agents, options_);
  rngs_.reserve(static_cast<std::size_t>(agents));
  for (int k = 0; k < agents; ++k)
    rngs_.emplace_back(seed,
                       std::initializer_list<std::uint64_t>{kSafetyStream, static_cast<std::uint64_t>(k)});
}

// Agent i's range to j: the true one plus the scenario's noise, NaN when it does not arrive.
double SafetyLayer::measure(Eigen::Index i, Eigen::Index j) noexcept {
  Rng& rng = rngs_[static_cast<std::size_t>(i)];
  double d = ((*points_).col(i) - (*points_).col(j)).norm() + noise_.sample(rng);
  if (noise_.outlier_probability > 0.0 && rng.uniform01() < noise_.outlier_probability)
    d += rng.uniform(noise_.outlier_low, noise_.outlier_high);
  if (noise_.dropout > 0.0 && rng.uniform01() < noise_.dropout)
    return std::numeric_limits<double>::quiet_NaN();
  return std::max(d, 0.0);
}

void SafetyLayer::filter(const Eigen::MatrixXd& states, const Eigen::MatrixXd& points,
                         const Eigen::MatrixXd& own, const Eigen::MatrixXd& known,
                         const unsigned char* moving, Eigen::MatrixXd& commands) noexcept {
  points_ = &points;
  own_points_ = &own;
  known_points_ = &known;
  if (!settings_.filter_on) return;  // the record only: the body applies its own limits
  const Eigen::MatrixXd* damping = std::visit([](const auto& b) { return look_ahead(b); }, model_.body);
  const bool di = damping != nullptr;
  // The barrier points and the commands the filter sees: p and u, or (double integrator)
  // q = p + v / κ and w = q' = v + (u - D v) / κ.
  if (di) {
    velocities_ = states.bottomRows(n_);
    own_ = own + velocities_ / kappa_;
    known_ = known + velocities_ / kappa_;
    nominal_ = velocities_;
    nominal_ += commands / kappa_;
    nominal_.noalias() -= (1.0 / kappa_) * *damping * velocities_;
  } else {
    own_ = own;
    known_ = known;
    nominal_ = commands;
  }
  // Sidestep (off by default): an agent stopped for half the deadlock time turns right for
  // the next deadlock_time seconds: its nominal command turned a quarter turn clockwise (in
  // 3-D about z). A pinned ring can then slide along its neighbours (a roundabout), where the
  // inward pull projects to zero.
  if (settings_.sidestep)
    for (int k = 0; k < m_; ++k) {
      auto& left = sidestep_left_[static_cast<std::size_t>(k)];
      if (stopped_for_[static_cast<std::size_t>(k)] >= 0.5 * settings_.deadlock_time)
        left = settings_.deadlock_time;
      if (!(left > 0.0)) continue;
      left -= step_;
      const double x = nominal_(0, k), y = nominal_(1, k);
      nominal_(0, k) = y;
      nominal_(1, k) = -x;
    }
  auto relative = [&](Eigen::Index i, Eigen::Index j, Eigen::VectorXd& e) {
    // Direction from what i knows, length from its measured range (§8.1).
    const double measured = measure(i, j);
    Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3, 1> position =
        (*own_points_).col(i) - (*known_points_).col(j);
    const double known_length = position.norm();
    if (std::isfinite(measured) && known_length > 0.0) position *= measured / known_length;
    e = position;
    if (di) e += (velocities_.col(i) - velocities_.col(j)) / kappa_;
  };
  auto safest = [&](Eigen::Index, auto&& column) { column.setZero(); };  // hold; for q: w = 0 brakes
  const BarrierStepStatistics stats =
      filter_commands(options_, ws_, own_, known_, moving, relative, safest, nominal_);
  infeasible_ += stats.infeasible;
  constrained_ += stats.constrained;
  for (int k = 0; k < m_; ++k) {
    if (moving && !moving[k]) continue;
    ++filtered_;
    auto u = nominal_.col(k);
    std::visit([&](const auto& b) { scale_into_limits(b, states, k, u); }, model_.body);
    if (di) {
      // u = κ (w - v) + D v.
      commands.col(k) = kappa_ * (u - velocities_.col(k));
      commands.col(k).noalias() += *damping * velocities_.col(k);
    } else {
      commands.col(k) = u;
    }
  }
}

void SafetyLayer::watch(const Eigen::MatrixXd& points) noexcept {
  // The pairs closer than 2 r among each agent's k nearest (true positions), and the walls.
  true_grid_.build(points, Eigen::MatrixXd());
  // Closer than 2 r by more than rounding: a barrier held at h = 0 with exact ranges (margin 0)
  // keeps pairs at D to the last bits, which is contact, not a collision.
  const double contact = 2.0 * settings_.filter.radius * (1.0 - 1e-9);
  double closest = std::numeric_limits<double>::infinity();
  const int k = settings_.filter.neighbours;
  for (int i = 0; i < m_; ++i) {
    if (!points.col(i).allFinite()) continue;
    const int found = true_grid_.nearest(points, points.col(i), i, k, index_.data(), d2_.data());
    if (found > 0) closest = std::min(closest, std::sqrt(d2_[0]));
    for (int l = 0; l < found; ++l) {
      if (!(std::sqrt(d2_[static_cast<std::size_t>(l)]) < contact)) break;
      const int j = index_[static_cast<std::size_t>(l)];
      const int a = std::min(i, j), b = std::max(i, j);
      const std::size_t pair = static_cast<std::size_t>(a) * static_cast<std::size_t>(m_) -
                               static_cast<std::size_t>(a) * static_cast<std::size_t>(a + 1) / 2 +
                               static_cast<std::size_t>(b - a - 1);
      collided_[pair] = 1;
    }
    if (settings_.filter.has_boundary()) {
      const double r = settings_.filter.radius;
      for (int c = 0; c < n_; ++c)
        if (points(c, i) < settings_.filter.lower[c] + r || points(c, i) > settings_.filter.upper[c] - r)
          exited_[static_cast<std::size_t>(i)] = 1;
    }
  }
  last_min_distance_ = closest;
  min_distance_ = std::min(min_distance_, closest);
}

void SafetyLayer::record_start(const Eigen::MatrixXd& points) noexcept { watch(points); }

void SafetyLayer::observe(const Eigen::MatrixXd& points, const unsigned char* away,
                          const Eigen::MatrixXd& motion, double dt) noexcept {
  watch(points);
  step_ = dt;
  for (int k = 0; k < m_; ++k) {
    auto& stopped = stopped_for_[static_cast<std::size_t>(k)];
    // The motion low-passed over a quarter of deadlock_time, so range noise's jitter of the
    // command does not count as moving.
    const double blend = std::min(1.0, dt / (0.25 * settings_.deadlock_time));
    average_motion_.col(k) += blend * (motion.col(k) - average_motion_.col(k));
    const bool still = away[k] && average_motion_.col(k).norm() < settings_.deadlock_speed;
    stopped = still ? stopped + dt : 0.0;
    if (stopped >= settings_.deadlock_time) deadlocked_[static_cast<std::size_t>(k)] = 1;
  }
}

SafetyResult SafetyLayer::result() const {
  SafetyResult r;
  r.radius = settings_.filter.radius;
  r.margin = settings_.filter.margin;
  r.min_distance = min_distance_;
  for (const unsigned char c : collided_) r.collisions += c;
  for (const unsigned char c : exited_) r.boundary_exits += c;
  for (const unsigned char c : deadlocked_) r.deadlocked += c;
  r.infeasible_steps = infeasible_;
  r.active_fraction =
      filtered_ > 0 ? static_cast<double>(constrained_) / static_cast<double>(filtered_) : 0.0;
  return r;
}

}  // namespace dcoupling
