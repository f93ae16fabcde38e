#pragma once
/// What the linear analysis predicts before simulating (docs/theory.md §3, the paper's
/// eq. (7) [eq:distance-coupled_control_shifted]). With true anchors a_i = T ã_i + r and
/// exact distances the estimate is x̃ = T^T (x - r) + c_T, so the closed loop is
/// x' = C T^T (x - x*) with x* = r + T^{-T} (x_eq - c_T).
#include <Eigen/Core>
#include <complex>
#include <optional>
#include <string>
#include <vector>

#include "dcoupling/analysis/sampled_loop.hpp"
#include "dcoupling/analysis/stability.hpp"
#include "dcoupling/control/agent_model.hpp"
#include "dcoupling/control/homing_controller.hpp"
#include "dcoupling/estimation/distance_coupled_estimator.hpp"
#include "dcoupling/geometry/transform.hpp"

namespace dcoupling {

struct HomingPrediction {
  /// C T^T for the single integrator (and a unicycle's ranging point); the double
  /// integrator's [[0, I], [C T^T, -D]] (AgentModel::closed_loop_matrix).
  Eigen::MatrixXd closed_loop_matrix;
  std::vector<std::complex<double>> eigenvalues;  ///< of C T^T, sorted by real part, descending
  StabilityClassification stability;              ///< the shared classifier on C T^T
  Verdict verdict = Verdict::unstable;            ///< stability.verdict
  bool stable = false;                            ///< verdict == stable (Hurwitz beyond rounding)
  Eigen::VectorXd estimate_offset;                ///< c_T (zero for orthogonal T)
  std::string note;                               ///< AgentModel::prediction_note()
  /// control.period set: the sampled-data loop with its delay, which then decides.
  std::optional<SampledLoopPrediction> sampled;
  Verdict deciding_verdict() const { return sampled ? sampled->verdict : verdict; }
};

/// The one Hurwitz test of the homing loop x' = C T^T (x - x*): the shared classifier on
/// C T^T (gain C, the placement error's linear part T, both n x n). predict_homing, the
/// sweeps' homing column and the formation's homing bound (T = R(theta)) all use it.
StabilityClassification classify_homing_loop(const Eigen::MatrixXd& gain,
                                             const Eigen::MatrixXd& anchor_linear);

/// believed: estimator on ã; world_T_anchor: the true placement error; control: sampled
/// data (analysis/sampled_loop.hpp) when its period is set.
HomingPrediction predict_homing(const DistanceCoupledEstimator& believed,
                                const AffineTransform& world_T_anchor, const HomingController& controller,
                                const AgentModel& model = {}, const SampledControl& control = {});

/// Equilibrium x* = r + T^{-T} (x_eq - c_T) for one target x_eq.
Eigen::VectorXd predicted_equilibrium(const HomingPrediction& prediction,
                                      const AffineTransform& world_T_anchor, const Eigen::VectorXd& target);

/// The estimate's affine map under placement error: c_T = W (|T ã_i|^2 - |ã_i|^2)_i.
Eigen::VectorXd placement_estimate_offset(const DistanceCoupledEstimator& believed,
                                          const AffineTransform& world_T_anchor);

}  // namespace dcoupling
