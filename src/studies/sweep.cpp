#include "dcoupling/studies/sweep.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <cmath>
#include <stdexcept>
#include <string>
#include <variant>

#include "dcoupling/analysis/formation_linearization.hpp"
#include "dcoupling/analysis/homing_prediction.hpp"
#include "dcoupling/analysis/sampled_loop.hpp"
#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/random.hpp"
#include "dcoupling/studies/parallel.hpp"

namespace dcoupling {

std::vector<double> inclusive_range(double from, double to, double step) {
  if (!std::isfinite(from) || !std::isfinite(to) || !std::isfinite(step))
    throw InvalidInput("range", "finite FROM:TO:STEP");
  if (step == 0.0 || (to - from) / step < -1e-9)
    throw InvalidInput("range", "a STEP that goes from FROM towards TO", "step " + value_text(step));
  const double count = std::floor((to - from) / step + 1e-9) + 1;
  if (count > 1e6) throw InvalidInput("range", "at most 1e6 values", value_text(count));
  std::vector<double> values;
  for (long i = 0; i < static_cast<long>(count); ++i) values.push_back(from + static_cast<double>(i) * step);
  return values;
}

std::uint8_t encode_trial(const TrialResult& r) {
  return static_cast<std::uint8_t>(static_cast<unsigned>(r.status) | (r.safety ? 4u : 0u) |
                                   (r.deadlocked ? 8u : 0u) | (r.collided ? 16u : 0u));
}

TrialResult decode_trial(std::uint8_t byte) {
  const unsigned status = byte & 3u;
  if (byte > 31u || status > static_cast<unsigned>(RunStatus::diverged) || (!(byte & 4u) && (byte & 24u)))
    throw InvalidInput("trial outcome", "converged, diverged or max_time (and the safety bits)",
                       value_text(byte));
  TrialResult r(static_cast<RunStatus>(status));
  r.safety = byte & 4u;
  r.deadlocked = byte & 8u;
  r.collided = byte & 16u;
  return r;
}

void count_trial(SweepCell& cell, const TrialResult& r) {
  switch (r.status) {
    case RunStatus::converged: ++cell.converged; break;
    case RunStatus::diverged: ++cell.diverged; break;
    case RunStatus::max_time: ++cell.undecided; break;
  }
  if (!r.safety) return;
  ++cell.safety_trials;
  cell.deadlock_trials += r.deadlocked;
  cell.collision_trials += r.collided;
}

std::vector<SweepAxis> sweep_axes(const SweepSpec& spec) {
  std::vector<SweepAxis> axes;
  if (!spec.rotations_deg.empty()) axes.push_back({SweepAxis::Kind::rotation, 0});
  for (std::size_t k = 0; k < spec.keys.size(); ++k) {
    if (spec.keys[k].values.empty())
      throw InvalidInput("sweep", "values for key " + spec.keys[k].key, "none");
    axes.push_back({SweepAxis::Kind::key, k});
  }
  if (!spec.perturbations.empty()) axes.push_back({SweepAxis::Kind::perturbation, 0});
  if (axes.size() > 2)
    throw InvalidInput("sweep", "at most two axes (rotations, perturbations and keys together)",
                       value_text(axes.size()));
  return axes;
}

std::vector<SweepCell> sweep_grid(const SweepSpec& spec, const PredictionFunction& predicted) {
  if (spec.trials < 1) throw InvalidInput("trials", "at least 1", value_text(spec.trials));
  const std::vector<SweepAxis> axes = sweep_axes(spec);
  auto size_of = [&](const SweepAxis& a) {
    switch (a.kind) {
      case SweepAxis::Kind::rotation: return spec.rotations_deg.size();
      case SweepAxis::Kind::perturbation: return spec.perturbations.size();
      case SweepAxis::Kind::key: break;
    }
    return spec.keys[a.key].values.size();
  };
  // An axis not swept is one value: the scenario's own (index 0, value 0 as before).
  auto place = [&](SweepPoint& p, const SweepAxis& a, std::size_t i) {
    const int index = static_cast<int>(i);
    switch (a.kind) {
      case SweepAxis::Kind::rotation: p.rotation_index = index, p.rotation_deg = spec.rotations_deg[i]; break;
      case SweepAxis::Kind::perturbation:
        p.perturbation_index = index, p.perturbation = spec.perturbations[i];
        break;
      case SweepAxis::Kind::key:
        p.key_index[a.key] = index, p.key_value[a.key] = spec.keys[a.key].values[i];
        break;
    }
  };
  const std::size_t rows = axes.empty() ? 1 : size_of(axes[0]);
  const std::size_t cols = axes.size() < 2 ? 1 : size_of(axes[1]);

  std::vector<SweepCell> cells;
  cells.reserve(rows * cols);
  for (std::size_t i = 0; i < rows; ++i)
    for (std::size_t j = 0; j < cols; ++j) {
      SweepCell cell;
      if (!axes.empty()) place(cell.point, axes[0], i);
      if (axes.size() > 1) place(cell.point, axes[1], j);
      cell.trials = spec.trials;
      cell.prediction = predicted(cell.point);
      cell.predicted_stable = cell.prediction == Verdict::stable;
      cells.push_back(cell);
    }
  return cells;
}

std::uint64_t sweep_trial_seed(std::uint64_t seed, const SweepPoint& p, std::uint64_t trial) {
  return derive_seed(seed, {static_cast<std::uint64_t>(p.rotation_index),
                            static_cast<std::uint64_t>(p.perturbation_index), trial});
}

std::vector<SweepCell> run_sweep(const SweepSpec& spec, const TrialFunction& trial,
                                 const PredictionFunction& predicted,
                                 const std::function<void(std::size_t, std::size_t)>& progress) {
  std::vector<SweepCell> cells = sweep_grid(spec, predicted);
  const std::size_t total = cells.size() * static_cast<std::size_t>(spec.trials);
  std::vector<TrialResult> outcomes(total);
  parallel_for(
      total, spec.threads,
      [&](std::size_t task, int) {
        const std::size_t c = task / static_cast<std::size_t>(spec.trials);
        const std::size_t t = task % static_cast<std::size_t>(spec.trials);
        const SweepPoint& p = cells[c].point;
        outcomes[task] = trial(p, sweep_trial_seed(spec.seed, p, t));
      },
      progress ? std::function<void(std::size_t)>([&](std::size_t done) { progress(done, total); })
               : std::function<void(std::size_t)>());

  for (std::size_t task = 0; task < total; ++task)
    count_trial(cells[task / static_cast<std::size_t>(spec.trials)], outcomes[task]);
  return cells;
}

Eigen::MatrixXd sweep_rotation_matrix(int n, double degrees) {
  if (n == 2) return rotation_2d(degrees);
  if (n == 3) return rotation_3d(Eigen::Vector3d::UnitZ(), degrees);
  throw InvalidInput("rotation sweep", "a 2-D or 3-D scenario", value_text(n) + "-D");
}

AffineTransform with_rotation(const AffineTransform& transform, double degrees) {
  AffineTransform out = transform;
  out.linear = sweep_rotation_matrix(transform.dimension(), degrees) * transform.linear;
  return out;
}

namespace {
HomingScenario rotated(const HomingScenario& scenario, const SweepPoint& point, bool keep_rotation) {
  HomingScenario s = scenario;
  if (!keep_rotation) s.world_T_anchor = with_rotation(scenario.world_T_anchor, point.rotation_deg);
  return s;
}
}  // namespace

TrialResult homing_trial(const HomingScenario& scenario, const SimulationOptions& options,
                         const SweepPoint& point, bool keep_rotation, std::uint64_t trial_seed) {
  HomingScenario s = rotated(scenario, point, keep_rotation);
  Rng rng(trial_seed, {0});
  for (Eigen::Index k = 0; k < s.starts.size(); ++k)
    s.starts(k) += rng.uniform(-point.perturbation, point.perturbation);
  const PreparedHoming prepared = prepare_homing(s);
  return TrialResult::of(
      simulate_homing(prepared.problem, prepared.agents, options, derive_seed(trial_seed, {1})));
}

Verdict homing_sweep_prediction(const HomingScenario& scenario, const SweepPoint& point, bool keep_rotation) {
  const HomingScenario s = rotated(scenario, point, keep_rotation);
  // The agent's body decides (a double integrator lifts C T^T), as in predict_homing.
  const Eigen::MatrixXd position_loop = s.gain * s.world_T_anchor.linear.transpose();
  const int n = static_cast<int>(position_loop.rows());
  // Sampled-data control: the lifted loop at (T, d) decides, as in summary.json.
  if (s.control.sampled())
    return SampledLoop(position_loop, s.model, n).evaluate(s.control.period, s.control.delay).verdict;
  return classify_stability(s.model.closed_loop_matrix(position_loop, n)).verdict;
}

Eigen::MatrixXd formation_trial_rotation(const FormationScenario& scenario, const SweepPoint& point,
                                         bool sweep_rotation) {
  const int n = scenario.dimension();
  Eigen::MatrixXd rotation =
      scenario.start.rotation.size() > 0 ? scenario.start.rotation : Eigen::MatrixXd::Identity(n, n);
  if (sweep_rotation) rotation = sweep_rotation_matrix(n, point.rotation_deg) * rotation;
  return rotation;
}

TrialResult formation_trial(const FormationProblem& problem, const FormationScenario& scenario,
                            const SimulationOptions& options, const SweepPoint& point, bool sweep_rotation,
                            bool sweep_perturbation, std::uint64_t trial_seed) {
  FormationScenario s = scenario;
  if (sweep_rotation) s.start.rotation = formation_trial_rotation(scenario, point, true);
  if (sweep_perturbation) s.start.perturbation = point.perturbation;
  const Eigen::MatrixXd start = formation_start(s, derive_seed(trial_seed, {0}));
  return TrialResult::of(simulate_formation(problem, start, options, derive_seed(trial_seed, {1})));
}

Verdict formation_sweep_prediction(const FormationProblem& problem, const FormationScenario& scenario,
                                   const SweepPoint& point, bool sweep_rotation) {
  // Explicit start positions are never rotated (formation_start returns them as given).
  const int n = problem.dimension();
  const Eigen::MatrixXd rotation = scenario.start.positions.size() > 0
                                       ? Eigen::MatrixXd::Identity(n, n)
                                       : formation_trial_rotation(scenario, point, sweep_rotation);
  // Nothing computed (a gradient group beyond the dense limit): unknown, never a guess.
  if (!linearization_affordable(problem.controller)) return Verdict::unknown;
  const FormationLinearization l =
      linearize_formation(problem.controller, rotation * problem.target(), problem.model);
  if (!problem.control.sampled()) return l.verdict;
  return sampled_loop(l, problem.model).evaluate(problem.control.period, problem.control.delay).verdict;
}

Verdict homing_bound_prediction(const Eigen::MatrixXd& gain, double rotation_deg) {
  const int n = static_cast<int>(gain.rows());
  return classify_homing_loop(gain, sweep_rotation_matrix(n, rotation_deg)).verdict;
}

}  // namespace dcoupling
