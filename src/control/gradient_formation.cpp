#include "dcoupling/control/gradient_formation.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <Eigen/SVD>
#include <cmath>
#include <stdexcept>
#include <string>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/estimation/pair_set.hpp"

namespace dcoupling {
namespace {

std::string pair_text(int i, int j) { return "[" + value_text(i) + ", " + value_text(j) + "]"; }

}  // namespace

std::vector<std::pair<int, int>> GradientFormation::complete_graph(int agent_count) {
  std::vector<std::pair<int, int>> edges;
  for (int i = 0; i < agent_count; ++i)
    for (int j = i + 1; j < agent_count; ++j) edges.emplace_back(i, j);
  return edges;
}

GradientFormation::GradientFormation(Eigen::MatrixXd target, double gain,
                                     std::vector<std::pair<int, int>> edges)
    : target_(std::move(target)), gain_(gain), edges_(std::move(edges)) {
  const int n = dimension(), m = agent_count();
  if (n < 1) throw InvalidInput("formation", "points with at least 1 coordinate", "0");
  if (m < 2) throw InvalidInput("formation", "at least 2 agents", value_text(m));
  if (!target_.allFinite()) throw InvalidInput("formation", "finite coordinates");
  if (!std::isfinite(gain_) || gain_ <= 0.0)
    throw InvalidInput(
        "gain",
        "k > 0 for the gradient law u_i = -k sum (|x_i - x_j|^2 - d*^2)(x_i - x_j) (k < 0 climbs the "
        "potential away from the formation, k = 0 never moves)",
        number_text(gain_));
  if (edges_.empty()) edges_ = complete_graph(m);

  check_index_pairs(edges_, m, "edges", "agent", "edge");
  std::vector<int> degree(m, 0);
  for (std::size_t r = 0; r < edges_.size(); ++r) {
    const auto [i, j] = edges_[r];
    if ((target_.col(i) - target_.col(j)).norm() == 0.0)
      throw InvalidInput("edges", {r}, "agents at distinct target positions",
                         pair_text(i, j) + " both at the same point");
    ++degree[i];
    ++degree[j];
  }

  neighbour_begin_.assign(m + 1, 0);
  for (int i = 0; i < m; ++i) neighbour_begin_[i + 1] = neighbour_begin_[i] + degree[i];
  neighbours_.resize(neighbour_begin_[m]);
  target_squared_.resize(neighbour_begin_[m]);
  std::vector<int> fill(neighbour_begin_.begin(), neighbour_begin_.end() - 1);
  edge_target_squared_.reserve(edges_.size());
  for (const auto& [i, j] : edges_) {
    const double d2 = (target_.col(i) - target_.col(j)).squaredNorm();
    edge_target_squared_.push_back(d2);
    neighbours_[fill[i]] = j;
    target_squared_[fill[i]++] = d2;
    neighbours_[fill[j]] = i;
    target_squared_[fill[j]++] = d2;
  }
}

int GradientFormation::rigidity_rank() const {
  const int n = dimension(), m = agent_count();
  Eigen::MatrixXd rigidity = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(edges_.size()), n * m);
  for (std::size_t r = 0; r < edges_.size(); ++r) {
    const auto [i, j] = edges_[r];
    const Eigen::VectorXd e = target_.col(i) - target_.col(j);
    rigidity.block(static_cast<Eigen::Index>(r), n * i, 1, n) = e.transpose();
    rigidity.block(static_cast<Eigen::Index>(r), n * j, 1, n) = -e.transpose();
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(rigidity);
  svd.setThreshold(1e-10);
  return static_cast<int>(svd.rank());
}

int GradientFormation::rigid_rank() const {
  const int n = dimension(), m = agent_count();
  return m >= n + 1 ? n * m - n * (n + 1) / 2 : m * (m - 1) / 2;
}

void GradientFormation::command(const Eigen::MatrixXd& positions,
                                Eigen::MatrixXd& command_out) const noexcept {
  DCOUPLING_CHECK_ARGUMENT_SHAPE(positions, dimension(), agent_count());
  DCOUPLING_CHECK_ARGUMENT_SHAPE(command_out, dimension(), agent_count());
  command_out.setZero();
  for (std::size_t r = 0; r < edges_.size(); ++r) {
    const auto [i, j] = edges_[r];
    const double d2 = (positions.col(i) - positions.col(j)).squaredNorm();
    const double weight = gain_ * (d2 - edge_target_squared_[r]);
    command_out.col(i) -= weight * (positions.col(i) - positions.col(j));
    command_out.col(j) += weight * (positions.col(i) - positions.col(j));
  }
}

// u = -grad V with V = k/4 sum_E (|e|^2 - d*^2)^2; at an equilibrium (|e| = d*) the Hessian is
// 2k R^T R.
Eigen::MatrixXd GradientFormation::jacobian(const Eigen::MatrixXd& at) const {
  const Eigen::Index n = at.rows(), m = at.cols();
  Eigen::MatrixXd jacobian = Eigen::MatrixXd::Zero(n * m, n * m);
  for (const auto& [i, j] : edges_) {
    const Eigen::VectorXd e = at.col(i) - at.col(j);
    const Eigen::MatrixXd block = -2.0 * gain_ * e * e.transpose();
    jacobian.block(n * i, n * i, n, n) += block;
    jacobian.block(n * j, n * j, n, n) += block;
    jacobian.block(n * i, n * j, n, n) -= block;
    jacobian.block(n * j, n * i, n, n) -= block;
  }
  return jacobian;
}

}  // namespace dcoupling
