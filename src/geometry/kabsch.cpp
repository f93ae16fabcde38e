#include "dcoupling/geometry/kabsch.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"

namespace dcoupling {
namespace {

void check_pair(const Eigen::MatrixXd& points, const Eigen::MatrixXd& reference) {
  if (points.rows() != reference.rows() || points.cols() != reference.cols())
    throw InvalidInput("kabsch", "points and reference of the same size (n x m, one point per column)",
                       shape_text(points) + " and " + shape_text(reference));
  const auto n = points.rows(), m = points.cols();
  if (n < 1) throw InvalidInput("kabsch", "points of dimension n >= 1", "0 rows");
  if (m < n)
    throw InvalidInput(
        "kabsch",
        "at least n = " + value_text(n) + " points in " + value_text(n) + "-D to determine a rotation",
        value_text(m));
  if (!points.allFinite() || !reference.allFinite())
    throw InvalidInput("kabsch", "finite coordinates", "a NaN or infinity");
}

// A point set this aligner can take: its n x m. `what` names it in the message.
void check_sized(const Eigen::MatrixXd& points, Eigen::Index n, Eigen::Index m, const char* what) {
  if (points.rows() != n || points.cols() != m)
    throw InvalidInput("kabsch",
                       value_text(n) + "x" + value_text(m) + " point sets (this aligner was sized for them)",
                       what + shape_text(points));
}

// Finite coordinates, checked on their centroid: a NaN or an infinity among the points makes
// the sum NaN or infinite, so this costs no pass of its own over the points (the formation
// step aligns every step). A sum beyond the double range is refused too: centring would give NaN.
void check_finite_centroid(const Eigen::VectorXd& centroid) {
  if (!centroid.allFinite())
    throw InvalidInput("kabsch", "finite coordinates",
                       "a NaN or infinity (or coordinates whose sum overflows)");
}

}  // namespace

Eigen::MatrixXd RigidAlignment::apply(const Eigen::MatrixXd& points) const {
  if (points.rows() != rotation.rows())
    throw InvalidInput("alignment", "points with " + value_text(rotation.rows()) + " coordinates",
                       value_text(points.rows()));
  return (rotation * points).colwise() + translation;
}

KabschAligner::KabschAligner(int dimension, int point_count)
    : centred_points_(dimension, point_count),
      centred_reference_(dimension, point_count),
      points_centroid_(dimension),
      reference_centroid_(dimension),
      residual_(dimension),
      cross_covariance_(dimension, dimension),
      signed_v_(dimension, dimension),
      rotation_(Eigen::MatrixXd::Identity(dimension, dimension)),
      translation_(Eigen::VectorXd::Zero(dimension)),
      svd_(dimension, dimension, Eigen::ComputeFullU | Eigen::ComputeFullV),
      lu_(dimension) {
  if (dimension < 1) throw InvalidInput("kabsch", "dimension n >= 1", value_text(dimension));
  if (point_count < dimension)
    throw InvalidInput("kabsch",
                       "at least n = " + value_text(dimension) + " points in " + value_text(dimension) +
                           "-D to determine a rotation",
                       value_text(point_count));
}

void KabschAligner::set_reference(const Eigen::MatrixXd& reference) {
  check_sized(reference, dimension(), point_count(), "a reference of ");
  if (!reference.allFinite())  // before any member changes: a refused reference leaves the last one
    throw InvalidInput("kabsch", "finite coordinates", "a NaN or infinity");
  reference_centroid_ = reference.rowwise().mean();
  centred_reference_ = reference.colwise() - reference_centroid_;
  has_reference_ = true;
}

void KabschAligner::align(const Eigen::MatrixXd& points, const Eigen::MatrixXd& reference) {
  check_pair(points, reference);
  set_reference(reference);
  align_to_reference(points);
}

double KabschAligner::formation_error(const Eigen::MatrixXd& points, const Eigen::MatrixXd& reference) {
  align(points, reference);
  return residual_norm_sum_;
}

double KabschAligner::formation_error_to_reference(const Eigen::MatrixXd& points) {
  align_to_reference(points);
  return residual_norm_sum_;
}

void KabschAligner::align_to_reference(const Eigen::MatrixXd& points) {
  if (!has_reference_) throw std::logic_error("kabsch: align_to_reference() before set_reference()");
  check_sized(points, dimension(), point_count(), "");
  points_centroid_ = points.rowwise().mean();
  check_finite_centroid(points_centroid_);
  centred_points_ = points.colwise() - points_centroid_;
  switch (dimension()) {
    case 2: align_fixed<2>(); break;
    case 3: align_fixed<3>(); break;
    default: align_general(); break;
  }
  translation_.noalias() = rotation_.lazyProduct(points_centroid_);
  translation_ = reference_centroid_ - translation_;
}

// The planar and spatial cases with fixed-size arithmetic (every formation step aligns once).
// In 2-D the best proper rotation has a closed form: tr(Ψ H) = cos θ (H00 + H11) + sin θ (H01 - H10)
// is largest at (cos θ, sin θ) parallel to (H00 + H11, H01 - H10); no SVD, never a reflection.
template <int N>
void KabschAligner::align_fixed() {
  using Points = Eigen::Matrix<double, N, Eigen::Dynamic>;
  using Square = Eigen::Matrix<double, N, N>;
  const Eigen::Index m = point_count();
  const Eigen::Map<const Points> P(centred_points_.data(), N, m), Q(centred_reference_.data(), N, m);
  Square H = Square::Zero();  // sum_k p_k q_k^T
  for (Eigen::Index k = 0; k < m; ++k) H.noalias() += P.col(k) * Q.col(k).transpose();
  Square rotation;
  if constexpr (N == 2) {
    const double c = H(0, 0) + H(1, 1), s = H(0, 1) - H(1, 0), r = std::hypot(c, s);
    const double cos_t = r > 0.0 ? c / r : 1.0, sin_t = r > 0.0 ? s / r : 0.0;
    rotation << cos_t, -sin_t, sin_t, cos_t;
  } else {
    // H = U S V^T; tr(Ψ H) is largest at Ψ = V U^T. If that is a reflection, flipping the
    // direction of the smallest singular value gives the best proper rotation.
    const Eigen::JacobiSVD<Square> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Square v = svd.matrixV();
    rotation.noalias() = v * svd.matrixU().transpose();
    if (rotation.determinant() < 0.0) {
      v.col(N - 1) *= -1.0;
      rotation.noalias() = v * svd.matrixU().transpose();
    }
  }
  cross_covariance_ = H;
  rotation_ = rotation;
  double squared = 0.0, norms = 0.0;
  for (Eigen::Index k = 0; k < m; ++k) {
    const double r2 = (rotation * P.col(k) - Q.col(k)).squaredNorm();
    squared += r2;
    norms += std::sqrt(r2);
  }
  rmsd_ = std::sqrt(squared / static_cast<double>(m));
  residual_norm_sum_ = norms;
}

void KabschAligner::align_general() {
  const Eigen::Index n = dimension(), m = point_count();
  // H = sum_k p_k q_k^T (centred); explicit loops keep this free of GEMM workspaces.
  cross_covariance_.setZero();
  for (Eigen::Index k = 0; k < m; ++k)
    for (Eigen::Index c = 0; c < n; ++c) {
      const double q = centred_reference_(c, k);
      for (Eigen::Index r = 0; r < n; ++r) cross_covariance_(r, c) += centred_points_(r, k) * q;
    }

  // As in align_fixed: Ψ = V U^T, with the smallest singular direction flipped on a reflection.
  svd_.compute(cross_covariance_, Eigen::ComputeFullU | Eigen::ComputeFullV);
  signed_v_ = svd_.matrixV();
  rotation_.noalias() = signed_v_.lazyProduct(svd_.matrixU().transpose());
  lu_.compute(rotation_);
  if (lu_.determinant() < 0.0) {
    signed_v_.col(n - 1) *= -1.0;
    rotation_.noalias() = signed_v_.lazyProduct(svd_.matrixU().transpose());
  }

  double squared = 0.0, norms = 0.0;
  for (Eigen::Index k = 0; k < m; ++k) {
    residual_.noalias() = rotation_.lazyProduct(centred_points_.col(k));
    residual_ -= centred_reference_.col(k);
    const double r2 = residual_.squaredNorm();
    squared += r2;
    norms += std::sqrt(r2);
  }
  rmsd_ = std::sqrt(squared / static_cast<double>(m));
  residual_norm_sum_ = norms;
}

RigidAlignment kabsch(const Eigen::MatrixXd& points, const Eigen::MatrixXd& reference) {
  check_pair(points, reference);
  KabschAligner aligner(static_cast<int>(points.rows()), static_cast<int>(points.cols()));
  aligner.align(points, reference);
  return aligner.alignment();
}

double rmsd(const Eigen::MatrixXd& points, const Eigen::MatrixXd& reference) {
  if (points.rows() != reference.rows() || points.cols() != reference.cols())
    throw InvalidInput("rmsd", "point sets of the same size",
                       shape_text(points) + " and " + shape_text(reference));
  if (points.cols() == 0) throw InvalidInput("rmsd", "at least one point", "none");
  return std::sqrt((points - reference).colwise().squaredNorm().mean());
}

double formation_error(const Eigen::MatrixXd& positions, const Eigen::MatrixXd& target) {
  check_pair(positions, target);
  KabschAligner aligner(static_cast<int>(positions.rows()), static_cast<int>(positions.cols()));
  return aligner.formation_error(positions, target);
}

}  // namespace dcoupling
