#include "dcoupling/analysis/sweep.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <stdexcept>
#include <string>

#include "dcoupling/analysis/parallel.hpp"
#include "dcoupling/core/random.hpp"

namespace dcoupling {

std::vector<double> inclusive_range(double from, double to, double step) {
  if (!std::isfinite(from) || !std::isfinite(to) || !std::isfinite(step))
    throw std::invalid_argument("range: expected finite FROM:TO:STEP");
  if (step == 0.0 || (to - from) / step < -1e-9)
    throw std::invalid_argument("range: expected a STEP that goes from FROM towards TO, got step " + std::to_string(step));
  const double count = std::floor((to - from) / step + 1e-9) + 1;
  if (count > 1e6) throw std::invalid_argument("range: expected at most 1e6 values, got " + std::to_string(count));
  std::vector<double> values;
  for (long i = 0; i < static_cast<long>(count); ++i) values.push_back(from + static_cast<double>(i) * step);
  return values;
}

std::vector<SweepCell> sweep_grid(const SweepSpec& spec, const PredictionFunction& predicted) {
  if (spec.trials < 1) throw std::invalid_argument("trials: expected at least 1, got " + std::to_string(spec.trials));
  const bool own_rotation = spec.rotations_deg.empty(), own_perturbation = spec.perturbations.empty();
  const std::vector<double> rotations = own_rotation ? std::vector<double>{0.0} : spec.rotations_deg;
  const std::vector<double> perturbations = own_perturbation ? std::vector<double>{0.0} : spec.perturbations;

  std::vector<SweepCell> cells;
  for (std::size_t i = 0; i < rotations.size(); ++i)
    for (std::size_t j = 0; j < perturbations.size(); ++j) {
      SweepCell cell;
      cell.point = {static_cast<int>(i), static_cast<int>(j), rotations[i], perturbations[j]};
      cell.trials = spec.trials;
      cell.predicted_stable = predicted(cell.point);
      cells.push_back(cell);
    }
  return cells;
}

std::uint64_t sweep_trial_seed(std::uint64_t seed, const SweepPoint& p, std::uint64_t trial) {
  return derive_seed(seed, {static_cast<std::uint64_t>(p.rotation_index), static_cast<std::uint64_t>(p.perturbation_index), trial});
}

std::vector<SweepCell> run_sweep(const SweepSpec& spec, const TrialFunction& trial, const PredictionFunction& predicted,
                                 const std::function<void(std::size_t, std::size_t)>& progress) {
  std::vector<SweepCell> cells = sweep_grid(spec, predicted);
  const std::size_t total = cells.size() * static_cast<std::size_t>(spec.trials);
  std::vector<RunStatus> outcomes(total, RunStatus::max_time);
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

  for (std::size_t task = 0; task < total; ++task) {
    SweepCell& cell = cells[task / static_cast<std::size_t>(spec.trials)];
    switch (outcomes[task]) {
      case RunStatus::converged: ++cell.converged; break;
      case RunStatus::diverged: ++cell.diverged; break;
      case RunStatus::max_time: ++cell.undecided; break;
    }
  }
  return cells;
}

AffineTransform with_rotation(const AffineTransform& transform, double degrees) {
  AffineTransform out = transform;
  const int n = transform.dimension();
  if (n == 2)
    out.linear = rotation_2d(degrees);
  else if (n == 3)
    out.linear = rotation_3d(Eigen::Vector3d::UnitZ(), degrees);
  else
    throw std::invalid_argument("rotation sweep: defined for 2-D and 3-D scenarios, got " + std::to_string(n) + "-D");
  return out;
}

namespace {
HomingScenario rotated(const HomingScenario& scenario, const SweepPoint& point, bool keep_rotation) {
  HomingScenario s = scenario;
  if (!keep_rotation) s.world_T_anchor = with_rotation(scenario.world_T_anchor, point.rotation_deg);
  return s;
}
}  // namespace

RunStatus homing_trial(const HomingScenario& scenario, const SimulationOptions& options, const SweepPoint& point,
                       bool keep_rotation, std::uint64_t trial_seed) {
  HomingScenario s = rotated(scenario, point, keep_rotation);
  Rng rng(trial_seed, {0});
  for (Eigen::Index k = 0; k < s.starts.size(); ++k) s.starts(k) += rng.uniform(-point.perturbation, point.perturbation);
  const PreparedHoming prepared = prepare_homing(s);
  return simulate_homing(prepared.problem, prepared.agents, options, derive_seed(trial_seed, {1})).status;
}

bool homing_predicted_stable(const HomingScenario& scenario, const SweepPoint& point, bool keep_rotation) {
  const HomingScenario s = rotated(scenario, point, keep_rotation);
  const DistanceCoupledEstimator estimator(s.believed_anchors, s.pairs);
  return predict_homing(estimator, s.world_T_anchor, HomingController{s.gain}).stable;
}

RunStatus formation_trial(const FormationProblem& problem, const FormationScenario& scenario,
                          const SimulationOptions& options, const SweepPoint& point, bool sweep_rotation,
                          bool sweep_perturbation, std::uint64_t trial_seed) {
  FormationScenario s = scenario;
  if (sweep_rotation) s.start.rotation = with_rotation(AffineTransform::identity(s.dimension()), point.rotation_deg).linear;
  if (sweep_perturbation) s.start.perturbation = point.perturbation;
  const Eigen::MatrixXd start = formation_start(s, derive_seed(trial_seed, {0}));
  return simulate_formation(problem, start, options, derive_seed(trial_seed, {1})).status;
}

bool formation_predicted_stable(const Eigen::MatrixXd& gain, const SweepPoint& point) {
  const int n = static_cast<int>(gain.rows());
  const Eigen::MatrixXd rotation = with_rotation(AffineTransform::identity(n), point.rotation_deg).linear;
  Eigen::EigenSolver<Eigen::MatrixXd> eig(gain * rotation.transpose(), false);
  return (eig.eigenvalues().real().array() < 0.0).all();
}

}  // namespace dcoupling
