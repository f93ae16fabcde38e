#pragma once
/// `dcoupling export`: the distance-coupled estimator and controller of a scenario as one
/// self-contained C99 header (also valid C++) for firmware: no Eigen, no heap, no library.
/// The header holds W and c of the closed form x = W d^2 + c (eq:distance-coupled_position),
/// the anchors centred on their centroid (for the estimate from the anchors that were heard),
/// the gain C and the targets of u = C (x - x_eq) (eq:control, eq:formation_control), in
/// float or double. The tool states the accuracy it checked, by running the header's own
/// arithmetic here in the chosen precision (`header_accuracy`).
#include <Eigen/Core>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dcoupling/scenario/scenario.hpp"
#include "dcoupling/sim/safety.hpp"

namespace dcoupling::codegen {

/// The type of every array and argument in the header (`typedef float PREFIX_real;`).
enum class HeaderPrecision { single_precision, double_precision };

/// Which controller the header holds: one agent homing on anchors, or one of a formation.
enum class ExportedTask { homing, formation };
/// "homing", "formation" (the scenario's `task:` words, written in the header's comment).
const char* to_string(ExportedTask task);

/// What goes into the header, in the library's conventions (points are columns).
struct ControllerExport {
  std::string source;                     ///< scenario file, named in the header's comment
  ExportedTask task = ExportedTask::homing;
  Eigen::MatrixXd anchors;                ///< n x p: the believed anchors (homing) or X_eq (formation)
  Eigen::MatrixXd weights;                ///< W, n x p (its rows sum to 0: W 1 = 0 for every pair set)
  Eigen::VectorXd offset;                 ///< c, n
  Eigen::VectorXd centroid;               ///< ā, the anchors' centroid, n
  Eigen::MatrixXd centred;                ///< a_i - ā, n x p
  Eigen::VectorXd centred_squared_norms;  ///< |a_i - ā|^2, p
  Eigen::MatrixXd gain;                   ///< C, n x n
  Eigen::MatrixXd targets;                ///< n x K: agent k's x_eq
  std::string pairs;                      ///< the pair set, described
  bool all_pairs = true;                  ///< every pair i < j; otherwise `pair_list` holds them
  std::vector<std::pair<int, int>> pair_list;
  double condition_number = 0.0;  ///< cond(A^T A) of the whole anchor set
  /// control.period / control.delay: the header gains <prefix>_sampled_step, the loop's
  /// zero-order hold and delay ring (period 0: continuous, not emitted).
  double control_period = 0.0;
  int control_delay = 0;
  /// agent_model: the header gains the body's step from u (single integrator with max_speed:
  /// <prefix>_velocity; double integrator: <prefix>_acceleration; unicycle: <prefix>_wheel_command).
  AgentModel model{};
  /// safety: (margin resolved): the header gains <prefix>_safety_filter, the barrier filter of
  /// docs/theory.md §8 between u and the body, from src/codegen/barrier_filter.h.
  std::optional<SafetySettings> safety{};
};

/// The model of a scenario. Throws io::InputError (located at the key) for what the header
/// cannot express: the gradient law (no position estimate), and any scenario key outside
/// the ones the export reads or knowingly leaves to the simulated world (`root` given).
ControllerExport controller_export(const scenario::Scenario& scenario,
                                   const scenario::YamlValue* root = nullptr);

/// Throws io::InputError at the first key of `root` the exported header does not express.
/// Keys read: anchors, formation, controller.{law, gain, pairs}, agents[].target, safety (but
/// deadlock.sidestep). Keys of
/// the simulated world, not of the controller: anchor_error, agents[].start, start, noise,
/// seed, simulation, task, name, description.
void check_exportable_keys(const scenario::YamlValue& root);

/// Throws io::InputError (located at the key that causes it when `root` is given) when a number of
/// the header does not fit `precision`: in float, a magnitude above FLT_MAX would print as inf
/// and a nonzero one below FLT_MIN would flush to zero (gain -1e300, anchors 1e-40 apart).
void check_representable(const ControllerExport& model, HeaderPrecision precision,
                         const scenario::YamlValue* root = nullptr);

/// True when `prefix` is a C identifier prefix: [A-Za-z_][A-Za-z0-9_]*, at most 32 characters.
bool is_c_prefix(const std::string& prefix);

/// The accuracy `c_header` states, from the header's own arithmetic run here in `precision`
/// with exact ranges (rounded to that precision) on a grid over twice the anchors' bounding
/// box (centred on the box, twice its width on every axis).
struct HeaderAccuracy {
  int grid_per_axis = 0;  ///< grid points per axis (grid_per_axis^n points)
  Eigen::VectorXd grid_low, grid_high;
  double estimate_error = 0.0;   ///< largest |x_hat - x| of PREFIX_estimate
  double estimate_bound = 0.0;   ///< stated: 2 x estimate_error, rounded up to 2 digits
  int subsets_checked = 0;       ///< anchor subsets PREFIX_estimate_available accepted and was checked on
  int subsets_refused = 0;       ///< subsets of >= n + 1 anchors it refused as degenerate
  bool every_subset = true;      ///< every subset of >= n + 1 anchors; else those missing one anchor
  double available_error = 0.0;  ///< largest |x_hat - x| of PREFIX_estimate_available over them
  double available_bound = 0.0;  ///< stated: 2 x available_error, rounded up to 2 digits
};

/// Runs the header's arithmetic; `c_header` prints the result in its comment and macros.
HeaderAccuracy header_accuracy(const ControllerExport& model, HeaderPrecision precision);

/// Relative pivot below which PREFIX_estimate_available calls a subset degenerate
/// (PREFIX_DEGENERATE_PIVOT: pivot of the L D L^T factor <= this x trace of the Gram matrix).
double degenerate_pivot(HeaderPrecision precision);

/// The header text; names are prefix_weights, prefix_estimate, PREFIX_DIMENSION, ...
/// Numbers are printed shortest round-trip in the chosen precision, so the header holds
/// exactly the library's doubles (double) or their nearest floats (float, `f` suffix).
std::string c_header(const ControllerExport& model, const std::string& prefix,
                     HeaderPrecision precision = HeaderPrecision::double_precision,
                     HeaderAccuracy* accuracy = nullptr);

}  // namespace dcoupling::codegen
