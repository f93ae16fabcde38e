#pragma once
/// Gradient-based distance formation control: the baseline the paper compares against
/// (Krick, Broucke and Francis; Dimarogonas and Johansson; the Oh-Park-Ahn survey):
///   u_i = -k sum_{j in N(i)} (|x_i - x_j|^2 - d*_ij^2) (x_i - x_j),   k > 0,
/// the gradient flow of V(X) = k/4 sum_{(i,j) in E} (|x_i - x_j|^2 - d*_ij^2)^2, with the
/// targets d*_ij = |x_eq,i - x_eq,j| taken from X_eq.
///
/// Unlike the distance-coupled law it needs the relative positions x_i - x_j (in agent i's
/// own frame: the law commutes with rotations). Range noise enters as measured distances
/// d̃_ij in place of |x_i - x_j| in the scalar factor; the direction x_i - x_j is exact.
#include <Eigen/Core>
#include <cmath>
#include <string_view>
#include <utility>
#include <vector>

#include "dcoupling/core/argument_checks.hpp"

namespace dcoupling {

class GradientFormation {
 public:
  static constexpr std::string_view name = "gradient";  ///< controller.law
  static constexpr bool has_estimates = false;          ///< it uses ranges and relative positions directly
  /// target: X_eq, n x m (m >= 2, finite); gain: k > 0 (k <= 0 ascends V or stands still);
  /// edges: undirected pairs (i, j) of agent indices, each once; empty means the complete
  /// graph. Throws std::invalid_argument naming the problem.
  GradientFormation(Eigen::MatrixXd target, double gain, std::vector<std::pair<int, int>> edges = {});

  static std::vector<std::pair<int, int>> complete_graph(int agent_count);

  int dimension() const { return static_cast<int>(target_.rows()); }
  int agent_count() const { return static_cast<int>(target_.cols()); }
  const Eigen::MatrixXd& target() const { return target_; }
  double gain() const { return gain_; }
  const std::vector<std::pair<int, int>>& edges() const { return edges_; }
  bool is_complete_graph() const { return edges_.size() == complete_edge_count(); }

  /// Rank of the rigidity matrix at X_eq (|E| x n m; one SVD, O(|E| (n m)^2): call it for
  /// small groups only), and the rank that makes the framework infinitesimally rigid:
  /// n m - n(n+1)/2 for m >= n + 1, m(m-1)/2 otherwise.
  int rigidity_rank() const;
  int rigid_rank() const;

  /// Agent i's command from its measured distances (length m, entry j its range to agent j;
  /// only neighbours are read; a NaN entry is a range that did not arrive: its term is left out) and the
  /// group positions X (n x m). Never allocates.
  template <class Positions, class Distances, class Command>
  void agent_command(const Eigen::MatrixBase<Positions>& positions, int agent,
                     const Eigen::MatrixBase<Distances>& distances,
                     const Eigen::MatrixBase<Command>& command_out) const noexcept {
    DCOUPLING_CHECK_ARGUMENT_SHAPE(positions, dimension(), agent_count());
    DCOUPLING_CHECK_ARGUMENT_SIZE(distances.size(), agent_count());
    DCOUPLING_CHECK_ARGUMENT_SIZE(command_out.size(), dimension());
    auto& u = const_cast<Eigen::MatrixBase<Command>&>(command_out);
    u.setZero();
    for (int e = neighbour_begin_[agent]; e < neighbour_begin_[agent + 1]; ++e) {
      const int j = neighbours_[e];
      const double d = distances[j];
      if (std::isnan(d)) continue;  // NaN: the range dropped out, the edge's term is left out this sample
      u.noalias() -= (gain_ * (d * d - target_squared_[e])) * (positions.col(agent) - positions.col(j));
    }
  }

  /// The group command with exact distances, U n x m (not aliasing positions). O(|E| n).
  void command(const Eigen::MatrixXd& positions, Eigen::MatrixXd& command_out) const noexcept;

  /// dvec(U)/dvec(X) at an equilibrium `at` (|x_i - x_j| = d*_ij on E): -2k R^T R, R the rigidity
  /// matrix there, n m x n m.
  Eigen::MatrixXd jacobian(const Eigen::MatrixXd& at) const;

 private:
  std::size_t complete_edge_count() const {
    const std::size_t m = target_.cols();
    return m * (m - 1) / 2;
  }

  Eigen::MatrixXd target_;
  double gain_ = 0.0;
  std::vector<std::pair<int, int>> edges_;
  std::vector<double> edge_target_squared_;  ///< d*_ij^2 per edge
  // Adjacency in compressed rows: agent i's neighbours are neighbours_[begin[i] .. begin[i+1]).
  std::vector<int> neighbour_begin_;
  std::vector<int> neighbours_;
  std::vector<double> target_squared_;  ///< d*_ij^2, aligned with neighbours_
};

}  // namespace dcoupling
