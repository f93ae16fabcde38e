#pragma once
/// `dcoupling export`: the distance-coupled estimator and controller of a scenario as one
/// self-contained C99 header (also valid C++) for firmware: no Eigen, no heap, no library.
/// The header holds W and c of the closed form x = W d^2 + c (eq:distance-coupled_position),
/// the gain C and the targets of u = C (x - x_eq) (eq:control, eq:formation_control).
#include <Eigen/Core>
#include <string>

#include "dcoupling/io/scenario.hpp"

namespace dcoupling::io {

/// What goes into the header, in the library's conventions (points are columns).
struct ControllerExport {
  std::string source;        ///< scenario file, named in the header's comment
  std::string task;          ///< "homing" or "formation"
  Eigen::MatrixXd anchors;   ///< n x p: the believed anchors (homing) or X_eq (formation)
  Eigen::MatrixXd weights;   ///< W, n x p
  Eigen::VectorXd offset;    ///< c, n
  Eigen::MatrixXd gain;      ///< C, n x n
  Eigen::MatrixXd targets;   ///< n x K: agent k's x_eq
  std::string pairs;         ///< the pair set, described
};

/// The model of a scenario. Throws InputError (located at controller.law) for a gradient
/// formation: that law has no position estimate to export.
ControllerExport controller_export(const Scenario& scenario, const YamlValue* root = nullptr);

/// True when `prefix` is a C identifier prefix: [A-Za-z_][A-Za-z0-9_]*, at most 32 characters.
bool is_c_prefix(const std::string& prefix);

/// The header text; names are prefix_weights, prefix_estimate, PREFIX_DIMENSION, ...
/// Numbers are printed shortest round-trip, so the header holds exactly the library's doubles.
std::string c_header(const ControllerExport& model, const std::string& prefix);

}  // namespace dcoupling::io
