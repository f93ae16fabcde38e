#pragma once
/// A group of m agents moving in lockstep under a formation law: the distance-coupled
/// controller (eq:formation_control) or the gradient baseline. The body is the problem's
/// AgentModel (the paper's single integrator x_k' = u_k by default); the laws see the ranging
/// points X, n x m; the formation error W is eq:formation_error on X.
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string_view>
#include <variant>
#include <vector>

#include "dcoupling/control/agent_model.hpp"
#include "dcoupling/control/formation_laws.hpp"
#include "dcoupling/control/sampled_control.hpp"
#include "dcoupling/core/random.hpp"
#include "dcoupling/estimation/range_subset_estimator.hpp"
#include "dcoupling/geometry/kabsch.hpp"
#include "dcoupling/sim/measurement.hpp"
#include "dcoupling/sim/safety.hpp"
#include "dcoupling/sim/simulation_options.hpp"

namespace dcoupling {

/// Agent k's range noise is drawn from Rng(seed, {kFormationNoiseStream, k}), m - 1 draws per
/// controller evaluation (one per other agent, in index order) whatever the law or the edge
/// list, so both laws see the same measurement errors.
inline constexpr std::uint64_t kFormationNoiseStream = 2;

/// One shape of a formation_schedule: its law (policy matrices built once) in force from t.
template <class Law>
struct BasicFormationPhase {
  double t = 0.0;
  Law controller;
};

/// The constant description of a formation run (the "model"), for a law and a body: the
/// library's FormationProblem holds any of its laws (FormationLawVariant) and bodies
/// (AgentModel); a law and a body defined outside the library run through the same loop as
/// BasicFormationProblem<TheirLaw, TheirBody> (sim/formation_loop.hpp, tests/extension).
template <class Law, class Body>
struct BasicFormationProblem {
  Law controller;
  /// With ideal ranges (NoiseModel::is_ideal) a law on estimates takes the O(m n^2) affine
  /// path (c); otherwise each agent estimates from its measured ranges, path (b).
  NoiseModel noise;
  Body model{};                      ///< the agents' body
  Eigen::VectorXd start_headings{};  ///< unicycle: θ_k(0), radians, m entries (empty: all 0)
  SampledControl control{};          ///< sampled-data control with delay (default: continuous)
  /// formation_schedule: every shape's law (the same law, m and n), schedule[0].t = 0, times
  /// strictly increasing; the shape in force at t is the last with t_k <= t (switch_step,
  /// sim/schedule.hpp). `controller` is then the last shape's (predictions are for it).
  /// Empty: `controller` throughout.
  std::vector<BasicFormationPhase<Law>> schedule{};
  /// Dropouts under a law on estimates: each shape's RangeSubsetEstimator (schedule order;
  /// without a schedule, controller's alone), built once by prepare_subset_estimators (which
  /// prepare_formation calls) so that the trials of a sweep share them. Empty, or not built for
  /// the shapes now in controller / schedule (anchors and pairs compared per call, O(m n)):
  /// simulate_formation builds them per call.
  std::vector<RangeSubsetEstimator> subset_estimators{};
  void prepare_subset_estimators() {
    subset_estimators.clear();
    if (!(noise.dropout > 0.0)) return;
    auto add = [this](const Law& law) {
      if (const FormationEstimator* estimates = law_estimates(law))
        subset_estimators.emplace_back(estimates->estimator());
    };
    if (schedule.empty()) add(controller);
    for (const auto& phase : schedule) add(phase.controller);
  }
  /// `safety:` (sim/safety.hpp): each agent's command filtered against the others' positions as
  /// the law knows them (distance-coupled: the estimates X̃; gradient: the relative positions
  /// it senses) and its measured ranges; the command is then held over each step.
  std::optional<SafetySettings> safety{};

  std::string_view law_name() const { return dcoupling::law_name(controller); }
  /// The law forms position estimates (FormationObserver::on_sample gets them).
  bool has_estimates() const { return law_has_estimates(controller); }
  const Eigen::MatrixXd& target() const { return law_target(controller); }
  /// X_eq of schedule[shape] (target() without a schedule).
  const Eigen::MatrixXd& target_in_force(int shape) const {
    if (schedule.empty()) return target();
    return law_target(schedule.at(static_cast<std::size_t>(shape)).controller);
  }
  int dimension() const { return static_cast<int>(target().rows()); }
  int agent_count() const { return static_cast<int>(target().cols()); }
};

using FormationPhase = BasicFormationPhase<FormationLawVariant>;
/// The library's formation problem: any of its laws, any of its bodies.
using FormationProblem = BasicFormationProblem<FormationLawVariant, AgentModel>;

struct FormationResult {
  RunStatus status = RunStatus::max_time;
  std::int64_t steps = 0;
  double time = 0.0;
  double initial_W = 0.0;
  double final_W = 0.0;
  int shape = 0;                    ///< formation_schedule: the shape in force at the end (W is to it)
  Eigen::MatrixXd final_positions;  ///< n x m, the last finite state
  RigidAlignment alignment;         ///< Kabsch of the final positions onto X_eq
  Eigen::MatrixXd aligned;          ///< Ψ X + ψ 1^T: the final formation in X_eq's frame
  std::optional<SafetyResult> safety{};  ///< with problem.safety
};

/// Receives recorded samples; on_sample must not throw.
class FormationObserver {
 public:
  virtual ~FormationObserver() = default;
  /// positions: X(t), n x m. estimates: the X̃ the distance-coupled controller used at t
  /// (n x m), or nullptr under the gradient law (it estimates nothing). W: eq:formation_error at X(t).
  virtual void on_sample(double t, const Eigen::MatrixXd& positions, const Eigen::MatrixXd* estimates,
                         double W) = 0;
  /// Called just before on_sample for the same sample when the model has state columns
  /// (AgentModel::state_column_names x m: velocities, headings); must not throw.
  virtual void on_state_columns(double /*t*/, const Eigen::MatrixXd& /*columns*/) {}
  /// With safety: the minimum pairwise distance at t, once per recorded step before its
  /// on_sample; must not throw.
  virtual void on_min_distance(double /*t*/, double /*distance*/) {}
};

/// Stands in for the distance-coupled law's estimator and controller inside
/// simulate_formation's loop (`dcoupling plant`: the controller is another process,
/// runtime/plant.hpp): the simulator measures agent k's ranges to the others with the draws
/// the law's measured path takes (noise, outliers; a lost range NaN; entry k, its own, 0) and
/// hands them over; the link returns x̃_k and u_k. Called wherever the law evaluates (every
/// integrator stage; each sample with control.period), agents in index order, `t` the step's
/// start time; and for the final row with `command` null.
class FormationControlLink {
 public:
  virtual ~FormationControlLink() = default;
  virtual void exchange(double t, int agent, const Eigen::VectorXd& ranges, Eigen::VectorXd& estimate,
                        Eigen::VectorXd* command) = 0;
};

/// (b) for the whole group: each agent measures its ranges to the others (noise from its own
/// generator rngs[k]) and forms x̃_k = W d_k^2 + c. O(m^2 n); never allocates.
void measured_formation_estimates(const FormationEstimator& formation, const Eigen::MatrixXd& positions,
                                  const NoiseModel& noise, Rng* rngs, FormationWorkspace& workspace,
                                  Eigen::MatrixXd& estimates_out) noexcept;

/// (b) with dropouts: agent k's estimate from the ranges that arrived (RangeSubsetEstimator
/// built on formation.estimator()); with fewer than n + 1, or arrived agents that do not span
/// n-D, column k of estimates_out is left as it was (the agent holds its last command).
/// Never allocates.
void measured_formation_estimates(const FormationEstimator& formation, const RangeSubsetEstimator& subsets,
                                  const Eigen::MatrixXd& positions, const NoiseModel& noise, Rng* rngs,
                                  FormationWorkspace& workspace, RangeSubsetWorkspace& subset_workspace,
                                  Eigen::MatrixXd& estimates_out) noexcept;

/// Runs from X(0) = start (n x m ranging points; at rest, facing problem.start_headings)
/// until W < converged_below (plus sum_k |v_k| for a double integrator; plus sum |u_k| over
/// the held and queued commands with control.period, judged at sample instants only, so a
/// group passing through its shape mid-period is not stopped) (converged), a coordinate leaves
/// [-diverged_above, diverged_above] or stops being finite (diverged), or the duration runs
/// out (max_time).
///
/// W is evaluated after every step: centroids, the n x n cross-covariance and its best
/// proper rotation (docs/theory.md §5), all in buffers of a KabschAligner sized before the
/// loop; O(m n^2 + n^3) per step. Nothing in the step loop (commands, integration, W,
/// status checks) allocates; only the observer may (tests/alloc/test_formation_no_allocation.cpp).
/// Throws std::invalid_argument on inconsistent sizes, a non-finite start or invalid options.
/// With a link (a law on estimates only) the estimates and commands come from it.
/// A law and a body of one's own: simulate_formation(BasicFormationProblem<Law, Body>, ...) in
/// sim/formation_loop.hpp, the same loop.
FormationResult simulate_formation(const FormationProblem& problem, const Eigen::MatrixXd& start,
                                   const SimulationOptions& options, std::uint64_t seed,
                                   FormationObserver* observer = nullptr,
                                   FormationControlLink* link = nullptr);

}  // namespace dcoupling
