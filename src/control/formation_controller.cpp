#include "dcoupling/control/formation_controller.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "dcoupling/control/homing_controller.hpp"
#include "dcoupling/core/argument_checks.hpp"

namespace dcoupling {
namespace {

// The estimator's anchors are the agents of the target formation; its errors say so.
EstimatorOptions formation_estimator_options() {
  EstimatorOptions options;
  options.field = "formation";
  options.members = "agents";
  return options;
}

}  // namespace

FormationWorkspace::FormationWorkspace(int dimension, int agent_count)
    : distances(agent_count),
      centroid(dimension),
      centred(dimension, agent_count),
      squared_norms(agent_count),
      estimate_linear(dimension, dimension),
      estimate_offset(dimension),
      noise_lanes(8 * std::max(agent_count - 1, 0)) {}

FormationEstimator::FormationEstimator(Eigen::MatrixXd target, PairSet pairs)
    : estimator_(std::move(target), std::move(pairs), formation_estimator_options()) {}

DistanceCoupledFormation::DistanceCoupledFormation(Eigen::MatrixXd target, Eigen::MatrixXd gain,
                                                   PairSet pairs)
    : estimates_(std::move(target), std::move(pairs)), gain_(std::move(gain)) {
  HomingController{gain_}.validate(dimension());
  gain_times_target_ = gain_ * estimates_.target();
}

DistanceCoupledFormation::DistanceCoupledFormation(Eigen::MatrixXd target, double alpha, PairSet pairs)
    : DistanceCoupledFormation(target, alpha * Eigen::MatrixXd::Identity(target.rows(), target.rows()),
                               std::move(pairs)) {}

namespace {

// (c) for a dimension known at compile time (the planar and spatial cases): one pass builds
// L = -2 sum_k w_k y_k^T and W q + c = sum_k w_k |y_k|^2 + c, a second applies them, all in
// registers. Same arithmetic as the general path below, without its dynamic-size loops.
template <int N>
void estimate_exact_fixed(const Eigen::MatrixXd& weights, const Eigen::VectorXd& offset,
                          const Eigen::MatrixXd& positions, FormationWorkspace& ws,
                          Eigen::MatrixXd& estimates_out) noexcept {
  using Points = Eigen::Matrix<double, N, Eigen::Dynamic>;
  using Vector = Eigen::Matrix<double, N, 1>;
  const Eigen::Index m = positions.cols();
  const Eigen::Map<const Points> X(positions.data(), N, m), W(weights.data(), N, m);
  Eigen::Map<Points> estimates(estimates_out.data(), N, m);
  const Vector centroid = X.rowwise().mean();
  Eigen::Matrix<double, N, N> linear = Eigen::Matrix<double, N, N>::Zero();
  Vector affine_offset = offset;
  for (Eigen::Index k = 0; k < m; ++k) {
    const Vector y = X.col(k) - centroid;
    linear.noalias() += W.col(k) * y.transpose();
    affine_offset += W.col(k) * y.squaredNorm();
  }
  linear *= -2.0;
  for (Eigen::Index k = 0; k < m; ++k)
    estimates.col(k).noalias() = linear * (X.col(k) - centroid) + affine_offset;
  ws.estimate_linear = linear;  // kept for inspection, like the general path
  ws.estimate_offset = affine_offset;
}

}  // namespace

void FormationEstimator::estimate_exact(const Eigen::MatrixXd& positions, FormationWorkspace& ws,
                                        Eigen::MatrixXd& estimates_out) const noexcept {
  DCOUPLING_CHECK_ARGUMENT_SHAPE(positions, dimension(), agent_count());
  DCOUPLING_CHECK_ARGUMENT_SHAPE(estimates_out, dimension(), agent_count());
  DCOUPLING_CHECK_ARGUMENT_SHAPE(ws.centred, dimension(), agent_count());
  const Eigen::MatrixXd& W = estimator_.squared_distance_weights();
  switch (dimension()) {
    case 2: return estimate_exact_fixed<2>(W, estimator_.offset(), positions, ws, estimates_out);
    case 3: return estimate_exact_fixed<3>(W, estimator_.offset(), positions, ws, estimates_out);
    default: break;
  }
  ws.centroid = positions.rowwise().mean();
  ws.centred = positions.colwise() - ws.centroid;
  ws.squared_norms = ws.centred.colwise().squaredNorm().transpose();
  // L = -2 W Y^T; lazyProduct keeps Eigen from reaching for a GEMM workspace.
  ws.estimate_linear.noalias() = W.lazyProduct(ws.centred.transpose());
  ws.estimate_linear *= -2.0;
  ws.estimate_offset.noalias() = W.lazyProduct(ws.squared_norms);
  ws.estimate_offset += estimator_.offset();
  estimates_out.noalias() = ws.estimate_linear.lazyProduct(ws.centred);
  estimates_out.colwise() += ws.estimate_offset;
}

void DistanceCoupledFormation::command(const Eigen::MatrixXd& estimates,
                                       Eigen::MatrixXd& command_out) const noexcept {
  DCOUPLING_CHECK_ARGUMENT_SHAPE(estimates, dimension(), agent_count());
  DCOUPLING_CHECK_ARGUMENT_SHAPE(command_out, dimension(), agent_count());
  command_out.noalias() = gain_.lazyProduct(estimates);
  command_out -= gain_times_target_;
}

// With exact distances X̃(X) is quadratic in X (L(Y) Y + W q(Y) + c), so U is too and a central
// difference is its exact derivative for any step: a step of the formation's own size keeps the
// rounding error near eps ‖J‖ (a small step would amplify it by 1/h, and split a defective
// eigenvalue far beyond the stability classifier's tolerance).
Eigen::MatrixXd DistanceCoupledFormation::jacobian(const Eigen::MatrixXd& at) const {
  const Eigen::Index n = at.rows(), m = at.cols(), size = n * m;
  const Eigen::VectorXd centroid = at.rowwise().mean();
  const double h = std::max(1.0, (at.colwise() - centroid).cwiseAbs().maxCoeff());
  FormationWorkspace ws(static_cast<int>(n), static_cast<int>(m));
  Eigen::MatrixXd estimates(n, m), plus(n, m), minus(n, m), X(n, m);
  Eigen::MatrixXd jacobian(size, size);
  for (Eigen::Index c = 0; c < size; ++c) {
    X = at;
    X(c % n, c / n) += h;
    estimate_exact(X, ws, estimates);
    command(estimates, plus);
    X(c % n, c / n) -= 2.0 * h;
    estimate_exact(X, ws, estimates);
    command(estimates, minus);
    jacobian.col(c) = (Eigen::Map<const Eigen::VectorXd>(plus.data(), size) -
                       Eigen::Map<const Eigen::VectorXd>(minus.data(), size)) /
                      (2.0 * h);
  }
  return jacobian;
}

DistanceCoupledFormation::JacobianFactors DistanceCoupledFormation::jacobian_factors(
    const Eigen::MatrixXd& at) const {
  DCOUPLING_CHECK_ARGUMENT_SHAPE(at, dimension(), agent_count());
  JacobianFactors f;
  f.centred = at.colwise() - at.rowwise().mean();
  const Eigen::MatrixXd& W = estimator().squared_distance_weights();
  f.loop = gain_ * (-2.0 * W * f.centred.transpose());
  f.coupling = -2.0 * gain_ * W;
  return f;
}

Eigen::MatrixXd DistanceCoupledFormation::JacobianFactors::apply(const Eigen::MatrixXd& v) const {
  // Σ_j u_j (y_k - y_j)ᵀ v_j = G y_k + g with G = Σ_j u_j v_jᵀ, g = -Σ_j u_j (y_j · v_j).
  const Eigen::MatrixXd G = coupling * v.transpose();
  const Eigen::VectorXd g = -(coupling * (centred.cwiseProduct(v)).colwise().sum().transpose());
  Eigen::MatrixXd out = loop * v + G * centred;
  out.colwise() += g;
  return out;
}

double DistanceCoupledFormation::JacobianFactors::frobenius_norm() const {
  const double m = static_cast<double>(centred.cols());
  const Eigen::RowVectorXd spread = centred.colwise().squaredNorm();
  const double trace = spread.sum();
  const double coupled = (coupling.colwise().squaredNorm().array() * (trace + m * spread.array())).sum();
  return std::sqrt(m * loop.squaredNorm() + coupled);
}

}  // namespace dcoupling
