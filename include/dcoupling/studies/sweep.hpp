#pragma once
/// Region-of-attraction sweeps: many seeded trials per grid point (rotation angle, start
/// perturbation size and/or scenario keys; at most two axes), run in parallel, counted by
/// outcome. Trial t at rotation i and perturbation j draws its randomness from
/// derive_seed(seed, {i, j, t}) alone, so the counts are identical for every thread count.
/// Scenario-key axes do not enter the seed: trial t sees the same draws at every key value
/// (common random numbers), so a difference along a key axis is the key's doing, and a cell
/// is the same as a sweep of the scenario with that value written in.
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "dcoupling/analysis/stability.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/homing_scenario.hpp"
#include "dcoupling/sim/simulation_options.hpp"

namespace dcoupling {

struct SweepPoint {
  int rotation_index = 0;
  int perturbation_index = 0;
  double rotation_deg = 0.0;
  double perturbation = 0.0;
  std::array<int, 2> key_index{};     ///< per SweepSpec::keys entry: the index of its value
  std::array<double, 2> key_value{};  ///< per SweepSpec::keys entry: its value here
};

struct SweepCell {
  SweepPoint point;
  int trials = 0, converged = 0, diverged = 0, undecided = 0;
  Verdict prediction = Verdict::unstable;  ///< the shared classifier's verdict at this point
  bool predicted_stable = false;           ///< prediction == stable
  /// With `safety:`: the trials that kept a record (all of them), those in which some agent
  /// deadlocked, and those in which some pair collided (sim/safety.hpp).
  int safety_trials = 0, deadlock_trials = 0, collision_trials = 0;
  double diverged_fraction() const { return trials ? static_cast<double>(diverged) / trials : 0.0; }
  double deadlock_rate() const {
    return safety_trials ? static_cast<double>(deadlock_trials) / safety_trials : 0.0;
  }
  double collision_rate() const {
    return safety_trials ? static_cast<double>(collision_trials) / safety_trials : 0.0;
  }
};

/// One trial's outcome: how it ended and, when the scenario has `safety:`, whether some agent
/// deadlocked and some pair collided. A status converts implicitly (a trial without safety).
struct TrialResult {
  RunStatus status = RunStatus::max_time;
  bool safety = false, deadlocked = false, collided = false;
  TrialResult() = default;
  TrialResult(RunStatus s) : status(s) {}  // NOLINT(google-explicit-constructor): a bare status is a result
  /// A simulation's: its status, and its safety record when it has one.
  template <class Result>
  static TrialResult of(const Result& result) {
    TrialResult r(result.status);
    if (result.safety)
      r.safety = true, r.deadlocked = result.safety->deadlocked > 0,
      r.collided = result.safety->collisions > 0;
    return r;
  }
};
/// The byte ranks and threads exchange (sweep_schedule.hpp): the status in the low two bits,
/// then safety, deadlocked and collided as bits 2, 3 and 4.
std::uint8_t encode_trial(const TrialResult& result);
/// The inverse; throws InvalidInput (field "trial outcome") for a byte encode_trial never writes.
TrialResult decode_trial(std::uint8_t byte);
/// Adds one trial to the cell's counts.
void count_trial(SweepCell& cell, const TrialResult& result);

/// A swept scenario key (`sweep --vary KEY=FROM:TO:STEP`). This layer knows only its name
/// and values; the trial and prediction functions apply them (scenario/scenario_sweep.hpp).
struct SweepKeyAxis {
  std::string key;  ///< the key path, e.g. noise.magnitude (roa.csv's column name)
  std::vector<double> values;
};

struct SweepSpec {
  std::vector<double> rotations_deg;  ///< empty: the scenario's own
  std::vector<double> perturbations;  ///< empty: the scenario's own
  std::vector<SweepKeyAxis> keys;     ///< at most two axes in all, counting the two above
  int trials = 100;
  int threads = 1;
  std::uint64_t seed = 1;
};

/// One trial: (grid point, its derived seed) -> outcome (max_time counts as undecided).
using TrialFunction = std::function<TrialResult(const SweepPoint&, std::uint64_t trial_seed)>;
using PredictionFunction = std::function<Verdict(const SweepPoint&)>;

/// One axis of the grid: which kind, and for a key its index in SweepSpec::keys.
struct SweepAxis {
  enum class Kind { rotation, key, perturbation };
  Kind kind = Kind::rotation;
  std::size_t key = 0;
};
/// The grid's axes in order, the first varying slowest: rotations, the keys in their order,
/// perturbations (so a rotation x perturbation grid is laid out as it always was). Throws
/// std::invalid_argument for more than two axes or a key without values.
std::vector<SweepAxis> sweep_axes(const SweepSpec& spec);

/// The grid (the product of sweep_axes, first axis slowest) and its cells, in grid order.
std::vector<SweepCell> run_sweep(
    const SweepSpec& spec, const TrialFunction& trial, const PredictionFunction& predicted,
    const std::function<void(std::size_t done, std::size_t total)>& progress = {});

/// The cells of that grid with their predictions and no outcomes yet (what run_sweep fills).
std::vector<SweepCell> sweep_grid(const SweepSpec& spec, const PredictionFunction& predicted);
/// The seed of trial t at grid point (i, j): derive_seed(seed, {i, j, t}).
std::uint64_t sweep_trial_seed(std::uint64_t seed, const SweepPoint& point, std::uint64_t trial);

/// Values FROM, FROM+STEP, ... up to TO (inclusive, to rounding); throws std::invalid_argument.
std::vector<double> inclusive_range(double from, double to, double step);

/// The rotation of `degrees` in n-D (2-D; about z in 3-D); throws for other dimensions.
Eigen::MatrixXd sweep_rotation_matrix(int dimension, double degrees);

/// The scenario's placement error with the swept rotation applied on top of it:
/// T becomes R(degrees) T, the translation r is kept.
AffineTransform with_rotation(const AffineTransform& transform, double degrees);

/// Homing trial: the swept rotation composed with the scenario's anchor_error (unless
/// `keep_rotation`), every agent's start moved by U[-perturbation, perturbation] per
/// coordinate, fresh noise.
TrialResult homing_trial(const HomingScenario& scenario, const SimulationOptions& options,
                         const SweepPoint& point, bool keep_rotation, std::uint64_t trial_seed);
/// The verdict on C (R(theta) T)^T (the composed map).
Verdict homing_sweep_prediction(const HomingScenario& scenario, const SweepPoint& point, bool keep_rotation);

/// The start rotation of a formation trial: R(theta) start.rotation when `sweep_rotation`,
/// else start.rotation (identity when empty).
Eigen::MatrixXd formation_trial_rotation(const FormationScenario& scenario, const SweepPoint& point,
                                         bool sweep_rotation);
/// Formation trial: the start rotated by formation_trial_rotation about the origin and
/// perturbed by point.perturbation (when `sweep_perturbation`), else the scenario's own;
/// fresh start perturbation and noise from `trial_seed`.
TrialResult formation_trial(const FormationProblem& problem, const FormationScenario& scenario,
                            const SimulationOptions& options, const SweepPoint& point, bool sweep_rotation,
                            bool sweep_perturbation, std::uint64_t trial_seed);
/// The law's own linearisation (formation_linearization.hpp) at R X_eq, R the trial's start
/// rotation, with the body and the sampled loop; reduced for a large distance-coupled group,
/// `unknown` where it is not computed (a gradient group beyond kMaxLinearizedCoordinates).
Verdict formation_sweep_prediction(const FormationProblem& problem, const FormationScenario& scenario,
                                   const SweepPoint& point, bool sweep_rotation);
/// The homing bound the paper compares formations with: the verdict on C R(theta)^T.
Verdict homing_bound_prediction(const Eigen::MatrixXd& gain, double rotation_deg);

}  // namespace dcoupling
