#pragma once
// The header's estimates run here (src/codegen/estimator.h compiled in the library): for the
// tests that compare a compiled header with it bit for bit. Not installed.
#include <Eigen/Core>
#include <vector>

#include "dcoupling/codegen/c_header.hpp"

namespace dcoupling::codegen {

/// The header's PREFIX_estimate in `precision` (the same kernel, the same rounded constants).
Eigen::VectorXd emulate_header_estimate(const ControllerExport& model, HeaderPrecision precision,
                                        const Eigen::VectorXd& ranges);
/// The header's PREFIX_estimate_available: returns its code (0, 1 fewer than n + 1 anchors
/// heard, 2 degenerate subset) and sets `position` only on 0.
int emulate_header_estimate_available(const ControllerExport& model, HeaderPrecision precision,
                                      const Eigen::VectorXd& ranges,
                                      const std::vector<unsigned char>& available, Eigen::VectorXd& position);

}  // namespace dcoupling::codegen
