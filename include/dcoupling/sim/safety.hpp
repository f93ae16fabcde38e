#pragma once
/// The `safety:` block in the simulators: the barrier filter (control/barrier_filter.hpp)
/// between the law's command and the body, fed with what each agent knows, and the episode's
/// safety record measured on the true positions (docs/theory.md §8).
///
/// Per body (§8.4): the single integrator is filtered directly; the unicycle through its
/// ranging point, the filtered u then scaled (never clipped per axis) into its speed and
/// turn-rate limits; the double integrator through the look-ahead point q = p + v / γ with
/// the braking margin max_speed / γ added to each agent's radius, and u = γ (w - v) + D v for
/// the filtered q' = w. With safety on, the command is held over each step (zero-order hold
/// at dt), which is what the discrete-time condition of §8.2 is about.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "dcoupling/control/agent_model.hpp"
#include "dcoupling/control/barrier_filter.hpp"
#include "dcoupling/control/sampled_control.hpp"
#include "dcoupling/core/random.hpp"
#include "dcoupling/sim/measurement.hpp"

namespace dcoupling {

/// Agent k's safety draws (its measured ranges to its neighbours, broadcast dropouts) come from
/// Rng(seed, {kSafetyStream, k}), so a filter leaves the law's noise streams as they were.
inline constexpr std::uint64_t kSafetyStream = 29;

struct SafetySettings {
  BarrierFilterOptions filter;   ///< radius, gamma, margin (resolved), neighbours, boundary
  bool margin_auto = false;      ///< margin was `auto` (filter.margin then holds the bound of §8.3)
  double deadlock_time = 5.0;    ///< s: stopped this long away from the target = deadlocked
  double deadlock_speed = 0.02;  ///< m/s: |applied command| below this is stopped
  bool sidestep = false;         ///< tie-breaking perturbation once stopped for half of deadlock_time
  /// false: the record alone (collisions, distances, deadlocks) with the law's commands passed
  /// through unfiltered, still held over each step: the same run as with the filter but for it
  /// (reproduce's swaps compare the two).
  bool filter_on = true;
  /// Throws InvalidInput (safety.<key>) for values out of range, and for a double integrator
  /// without agent_model.max_speed (its braking margin needs it).
  void validate(const AgentModel& model, int dimension, double dt) const;
};

/// §8.3: the bound δ on one measured range's error the noise model allows: ε (uniform), 4σ
/// (gaussian; exceeded with probability 6e-5), plus the NLOS excess's upper end when outliers are on.
double range_error_bound(const NoiseModel& noise);
/// §8.3: `margin: auto` = δ / 2 + e, e = ‖W‖₂ √p (2 d_max δ + δ²) the estimate's error bound
/// (§3.5) for weights W (n x p) and ranges up to d_max; W empty (the agent senses relative
/// positions): δ / 2 alone.
double auto_margin(const NoiseModel& noise, const Eigen::MatrixXd& weights, double largest_range);

/// The bound on the ranging point's speed: max_speed, the unicycle's
/// sqrt(max_speed² + (offset max_turn_rate)²); infinite without a bound.
double ranging_speed_bound(const AgentModel& model);

/// §8.3: the direction error |n - n̂| that the frame term of `margin: auto` covers: the known
/// relative positions turned by up to 30° (2 sin 15°).
inline constexpr double kFrameDirectionError = 0.5176380902050415;

/// §8.3: the distance-coupled formation's `margin: auto` term for its frame (X̃ = L(X) X + c, the
/// rows' directions L e, not e): a pair whose known direction is off by at most ε with
/// |u_i - u_j| <= V stays at least D - ε V / γ apart, so ε V / (2 γ) on the radius, with
/// ε = kFrameDirectionError and V = 2 v_max (ranging_speed_bound). 0 without a speed bound.
double frame_margin(const AgentModel& model, double gamma);

/// §8.3: homing's `margin: auto` term for late broadcasts: a neighbour's broadcast estimate of
/// sample s - d is in use until sample s + 1, so the position it gives lags the range measured
/// at the step by at most v_max (d + 1) T (d = control.delay, T = control.period), v_max the
/// bound on the ranging point's speed (the unicycle's sqrt(max_speed² + (offset max_turn_rate)²)).
/// 0 for continuous control (broadcasts every step) or without a speed bound.
double broadcast_delay_margin(const AgentModel& model, const SampledControl& control);

/// summary.json's `safety` record for one episode (true positions, ranging points).
struct SafetyResult {
  double radius = 0.0, margin = 0.0;
  double min_distance = 0.0;          ///< over every step and pair
  int collisions = 0;                 ///< pairs closer than 2 radius at some step, once per pair
  int boundary_exits = 0;             ///< agents whose disc left the arena at some step, once per agent
  std::int64_t infeasible_steps = 0;  ///< agent-steps whose QP was infeasible (held / braked)
  double active_fraction = 0.0;       ///< agent-steps with an active row / filtered agent-steps
  int deadlocked = 0;                 ///< agents stopped away from their target for deadlock_time
};

/// The filter and the record of one run, buffers sized once.
class SafetyLayer {
 public:
  SafetyLayer(const SafetySettings& settings, const AgentModel& model, const NoiseModel& noise, int dimension,
              int agents, std::uint64_t seed);

  /// Filters commands (n x m: the law's, for the double integrator its accelerations) in place.
  /// states (s x m) and points (n x m): the true states and ranging points (the measured ranges
  /// and the body's limits use them); own (n x m): each agent's estimate of its ranging point;
  /// known (n x m): the ranging points as the others know them. moving[k] == 0: agent k has
  /// stopped (its command is left). Never allocates.
  void filter(const Eigen::MatrixXd& states, const Eigen::MatrixXd& points, const Eigen::MatrixXd& own,
              const Eigen::MatrixXd& known, const unsigned char* moving, Eigen::MatrixXd& commands) noexcept;
  /// After a step: the true ranging points, which agents are away from their targets, and how
  /// each moves (n x m: the applied command, the double integrator's velocity); an agent away
  /// whose motion, low-passed over deadlock_time / 4, stays below deadlock_speed for
  /// deadlock_time is deadlocked. Never allocates.
  void observe(const Eigen::MatrixXd& points, const unsigned char* away, const Eigen::MatrixXd& motion,
               double dt) noexcept;
  /// Minimum pairwise distance at the last observe (or the first, from record_start).
  double last_min_distance() const { return last_min_distance_; }
  /// The start's distances and walls (before any step).
  void record_start(const Eigen::MatrixXd& points) noexcept;
  SafetyResult result() const;

 private:
  double measure(Eigen::Index i, Eigen::Index j) noexcept;
  void watch(const Eigen::MatrixXd& points) noexcept;

  SafetySettings settings_;
  BarrierFilterOptions options_;  ///< with the body's margin
  AgentModel model_;
  NoiseModel noise_;
  int n_, m_;
  double kappa_;  ///< the double integrator's look-ahead rate (= gamma)
  BarrierWorkspace ws_;
  NeighbourGrid true_grid_;
  std::vector<Rng> rngs_;
  Eigen::MatrixXd own_, known_, nominal_, velocities_, average_motion_;
  const Eigen::MatrixXd* points_ = nullptr;  // during filter(): the true ranging points
  const Eigen::MatrixXd* own_points_ = nullptr;
  const Eigen::MatrixXd* known_points_ = nullptr;
  std::vector<unsigned char> collided_, exited_, deadlocked_;
  std::vector<double> stopped_for_, sidestep_left_;
  double step_ = 0.0;  // dt, from observe
  std::vector<int> index_;
  std::vector<double> d2_;
  double min_distance_, last_min_distance_;
  std::int64_t infeasible_ = 0, constrained_ = 0, filtered_ = 0;
};

}  // namespace dcoupling
