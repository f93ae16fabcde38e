#pragma once
/// Kabsch / orthogonal Procrustes: the proper rigid motion that best superposes one point
/// set onto another (def:formation_equivalence), and the formation error of
/// eq:formation_error built on it.
///
/// Points are columns (n x m, column k of one set pairs with column k of the other). The
/// rotation minimises the sum of *squared* residuals; W then sums their *norms*, as the
/// paper defines it.
#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/SVD>

namespace dcoupling {

/// p -> rotation p + translation, with det(rotation) = +1.
struct RigidAlignment {
  Eigen::MatrixXd rotation;     ///< Ψ, n x n, proper (det +1)
  Eigen::VectorXd translation;  ///< ψ, n
  double rmsd = 0.0;            ///< sqrt(mean_k |Ψ p_k + ψ - q_k|^2) after alignment

  /// Ψ P + ψ 1^T for points P (n x m).
  Eigen::MatrixXd apply(const Eigen::MatrixXd& points) const;
};

/// Buffers for aligning n x m point sets, sized once: align() and formation_error() never
/// allocate (n = 2, 3 on fixed-size paths; otherwise a JacobiSVD of the n x n cross-covariance
/// and an LU of the candidate rotation, for the reflection test, preallocated here).
class KabschAligner {
 public:
  /// dimension n >= 1, point_count m >= max(n, 1) (fewer points leave the rotation undetermined).
  KabschAligner(int dimension, int point_count);

  int dimension() const { return static_cast<int>(cross_covariance_.rows()); }
  int point_count() const { return static_cast<int>(centred_points_.cols()); }

  /// Ψ, ψ minimising sum_k |Ψ p_k + ψ - q_k|^2 over proper rotations. Both n x m, finite.
  /// Throws std::invalid_argument on other sizes or non-finite input.
  void align(const Eigen::MatrixXd& points, const Eigen::MatrixXd& reference);

  /// W = sum_k |Ψ p_k + ψ - q_k| (eq:formation_error) after align(points, reference).
  double formation_error(const Eigen::MatrixXd& points, const Eigen::MatrixXd& reference);

  /// Keeps the reference Q (centred once) for the calls below: a simulation aligns every
  /// step onto the same target. Throws like align().
  void set_reference(const Eigen::MatrixXd& reference);
  /// align(points, Q) and formation_error(points, Q) for the reference of set_reference().
  void align_to_reference(const Eigen::MatrixXd& points);
  double formation_error_to_reference(const Eigen::MatrixXd& points);

  /// Results of the last align().
  const Eigen::MatrixXd& rotation() const { return rotation_; }
  const Eigen::VectorXd& translation() const { return translation_; }
  double rmsd() const { return rmsd_; }
  RigidAlignment alignment() const { return {rotation_, translation_, rmsd_}; }

 private:
  Eigen::MatrixXd centred_points_, centred_reference_;
  Eigen::VectorXd points_centroid_, reference_centroid_, residual_;
  Eigen::MatrixXd cross_covariance_;  ///< sum_k (p_k - p̄)(q_k - q̄)^T
  Eigen::MatrixXd signed_v_;
  Eigen::MatrixXd rotation_;
  Eigen::VectorXd translation_;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd_;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu_;
  double rmsd_ = 0.0;
  double residual_norm_sum_ = 0.0;  ///< W = sum_k |Ψ p_k + ψ - q_k| of the last align()
  bool has_reference_ = false;

  template <int N>
  void align_fixed();
  void align_general();
};

/// One-shot Kabsch: the proper rigid motion taking `points` onto `reference` (both n x m).
RigidAlignment kabsch(const Eigen::MatrixXd& points, const Eigen::MatrixXd& reference);

/// RMSD with no alignment: sqrt(mean_k |p_k - q_k|^2). Throws on mismatched sizes.
double rmsd(const Eigen::MatrixXd& points, const Eigen::MatrixXd& reference);

/// W(X) = sum_k |Ψ x_k + ψ - x_eq,k| (eq:formation_error), Ψ, ψ from Kabsch of X onto X_eq.
double formation_error(const Eigen::MatrixXd& positions, const Eigen::MatrixXd& target);

}  // namespace dcoupling
