#include "dcoupling/analysis/homing_prediction.hpp"

#include <Eigen/LU>
#include <algorithm>

namespace dcoupling {

Eigen::VectorXd placement_estimate_offset(const DistanceCoupledEstimator& believed,
                                          const AffineTransform& world_T_anchor) {
  const Eigen::MatrixXd& believed_anchors = believed.anchors();
  const Eigen::RowVectorXd norm_change = (world_T_anchor.linear * believed_anchors).colwise().squaredNorm() -
                                         believed_anchors.colwise().squaredNorm();
  return believed.squared_distance_weights() * norm_change.transpose();
}

StabilityClassification classify_homing_loop(const Eigen::MatrixXd& gain,
                                             const Eigen::MatrixXd& anchor_linear) {
  return classify_stability(gain * anchor_linear.transpose());
}

HomingPrediction predict_homing(const DistanceCoupledEstimator& believed,
                                const AffineTransform& world_T_anchor, const HomingController& controller,
                                const AgentModel& model, const SampledControl& control) {
  HomingPrediction out;
  const Eigen::MatrixXd position_loop = controller.gain * world_T_anchor.linear.transpose();
  out.closed_loop_matrix = model.closed_loop_matrix(position_loop, static_cast<int>(position_loop.rows()));
  out.note = model.prediction_note();
  out.stability = classify_stability(out.closed_loop_matrix);
  out.eigenvalues = out.stability.eigenvalues;
  out.verdict = out.stability.verdict;
  out.stable = out.verdict == Verdict::stable;
  out.estimate_offset = placement_estimate_offset(believed, world_T_anchor);
  if (control.sampled())
    out.sampled = SampledLoop(position_loop, model, static_cast<int>(position_loop.rows())).predict(control);
  return out;
}

Eigen::VectorXd predicted_equilibrium(const HomingPrediction& prediction,
                                      const AffineTransform& world_T_anchor, const Eigen::VectorXd& target) {
  return world_T_anchor.translation +
         world_T_anchor.linear.transpose().partialPivLu().solve(target - prediction.estimate_offset);
}

}  // namespace dcoupling
