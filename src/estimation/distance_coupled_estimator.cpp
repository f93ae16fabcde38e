#include "dcoupling/estimation/distance_coupled_estimator.hpp"

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"

namespace dcoupling {
namespace {

std::string format_point(const Eigen::VectorXd& v) {
  std::ostringstream os;
  os << '[';
  // Shortest round-trip text, as given: two anchors 1e-12 apart must not print alike.
  for (Eigen::Index i = 0; i < v.size(); ++i) os << (i ? ", " : "") << number_text(v[i]);
  os << ']';
  return os.str();
}

std::string format_scalar(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::string affine_dependence_name(int n) {
  if (n == 1) return "all at one point";
  if (n == 2) return "collinear";
  if (n == 3) return "coplanar";
  return "on one affine subspace of dimension < " + value_text(n);
}

void check_anchor_values(const Eigen::MatrixXd& anchors, const EstimatorOptions& options) {
  const int n = static_cast<int>(anchors.rows());
  const int p = static_cast<int>(anchors.cols());
  const std::string& field = options.field;
  if (n < 1) throw InvalidInput(field, "dimension n >= 1", "0 coordinates");
  if (p < n + 1)
    throw InvalidInput(
        field,
        "at least n + 1 = " + value_text(n + 1) + " " + options.members + " in " + value_text(n) + "-D",
        value_text(p));
  if (!anchors.allFinite()) {
    for (int i = 0; i < p; ++i)
      if (!anchors.col(i).allFinite())
        throw InvalidInput(field, {static_cast<std::size_t>(i)}, "finite coordinates",
                           format_point(anchors.col(i)));
  }
  const double extent = (anchors.rowwise().maxCoeff() - anchors.rowwise().minCoeff()).norm();
  const double tolerance = options.repeated_anchor_tolerance * std::max(extent, 1e-300);
  for (int i = 0; i < p; ++i)
    for (int j = i + 1; j < p; ++j)
      if ((anchors.col(i) - anchors.col(j)).norm() <= tolerance)
        throw InvalidInput(
            field, {static_cast<std::size_t>(i), static_cast<std::size_t>(j)}, "distinct " + options.members,
            format_point(anchors.col(i)) + " and " + format_point(anchors.col(j)) +
                ", closer than the tolerance " + format_scalar(tolerance) + " (" +
                format_scalar(options.repeated_anchor_tolerance) + " x the " + options.members + "' extent)");
}

std::vector<std::pair<int, int>> checked_pairs(const PairSet& set, int p) {
  if (set.kind == PairSet::Kind::reference && (set.reference_anchor < 0 || set.reference_anchor >= p))
    throw InvalidInput("pairs", "a reference anchor in [0, " + value_text(p - 1) + "]",
                       value_text(set.reference_anchor));
  auto pairs = set.expand(p);
  check_index_pairs(pairs, p, "pairs", "anchor", "pair");
  return pairs;
}

// cond(Bᵀ B) = (sigma_max / sigma_min)^2 from B's singular values (inf when rank-deficient).
double squared_condition_number(const Eigen::MatrixXd& b) {
  if (b.rows() < b.cols()) return std::numeric_limits<double>::infinity();  // fewer rows than unknowns
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(b);
  const auto& sigma = svd.singularValues();
  const double hi = sigma.maxCoeff(), lo = sigma.minCoeff();
  if (!(hi > 0.0) || !(lo > 0.0)) return std::numeric_limits<double>::infinity();
  return (hi / lo) * (hi / lo);
}

// The pseudo-inverse of the factored rows x cols matrix, cols x rows: what cod.pseudoInverse() gives,
// bit for bit, without its rows x rows identity (512 KiB and ~130 page faults at 256 agents). The
// solve maps each column of the identity on its own (Householder reflections, a triangular solve,
// the permutation), so solving blocks of columns gives the same digits; blocks are multiples of 8
// columns so that Eigen's matrix-vector kernel groups the columns as it does for the whole identity.
Eigen::MatrixXd pseudo_inverse(const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>& cod) {
  const Eigen::Index rows = cod.rows();
  constexpr Eigen::Index kBlock = 32;
  Eigen::MatrixXd out(cod.cols(), rows);
  for (Eigen::Index j = 0, width = 0; j < rows; j += width) {
    // A last single column would take Eigen's dot-product path (another rounding): it joins the block before.
    width = rows - j <= kBlock + 1 ? rows - j : kBlock;
    out.middleCols(j, width) = cod.solve(Eigen::MatrixXd::Identity(rows, rows).middleCols(j, width));
  }
  return out;
}

}  // namespace

DistanceCoupledEstimator::DistanceCoupledEstimator(Eigen::MatrixXd anchors, PairSet pair_set,
                                                   const EstimatorOptions& options)
    : anchors_(std::move(anchors)), pair_set_(std::move(pair_set)) {
  check_anchor_values(anchors_, options);
  const int n = dimension();
  const int p = anchor_count();
  // All pairs are valid by construction and never stored; other sets are checked and kept.
  if (pair_set_.kind != PairSet::Kind::all) pairs_ = checked_pairs(pair_set_, p);

  // Affine dependence of the anchors themselves, independent of the pair set. Everything
  // below works on the centred anchors M = Ã - ā 1ᵀ (or on B = P Ãᵀ) through an orthogonal
  // factorisation, never on S = M Mᵀ: squaring the matrix would square its condition number,
  // so the exact-distance estimate would lose eps cond(AᵀA) instead of eps sqrt(cond(AᵀA)).
  const Eigen::VectorXd centroid = anchors_.rowwise().mean();
  const Eigen::MatrixXd centred = anchors_.colwise() - centroid;
  const double scatter_condition = squared_condition_number(centred.transpose());  // cond(S)
  if (!(scatter_condition <= options.max_condition_number))
    throw InvalidInput(options.field,
                       options.members + " that span " + value_text(n) + "-D (not affinely dependent)",
                       value_text(p) + " " + options.members + " " + affine_dependence_name(n) +
                           " (cond(S) = " + value_text(scatter_condition) + ")");

  // W = -1/2 (Ã L Ãᵀ)^{-1} Ã L with L = PᵀP. For all pairs L = p I - 1 1ᵀ, so W = -1/2 (Mᵀ)⁺;
  // otherwise with B = P Ãᵀ (row r: (a_i - a_j)ᵀ for pair r = (i, j)), W = -1/2 B⁺ P.
  if (pair_set_.kind == PairSet::Kind::all) {
    condition_number_ = scatter_condition;  // AᵀA = 4 p S
    weights_ =
        -0.5 * pseudo_inverse(Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>(centred.transpose()));
    // W 1 = 0 holds exactly in exact arithmetic (M 1 = 0); rounded, the |x|^2 part of the
    // squared distances would leak through the smallest singular direction at eps cond(AᵀA).
    weights_.colwise() -= weights_.rowwise().mean();
  } else {
    Eigen::MatrixXd differences(static_cast<Eigen::Index>(pairs_.size()), n);
    for (std::size_t r = 0; r < pairs_.size(); ++r)
      differences.row(static_cast<Eigen::Index>(r)) =
          (anchors_.col(pairs_[r].first) - anchors_.col(pairs_[r].second)).transpose();
    condition_number_ = squared_condition_number(differences);
    if (!(condition_number_ <= options.max_condition_number))
      throw InvalidInput("pairs", "a pair set that makes A full column rank " + value_text(n),
                         "a rank-deficient A from " + pair_set_.describe() +
                             " (cond(A^T A) = " + value_text(condition_number_) + ")");
    const Eigen::MatrixXd b_plus =
        pseudo_inverse(Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>(differences));  // n x |I|
    weights_ = Eigen::MatrixXd::Zero(n, p);
    for (std::size_t r = 0; r < pairs_.size(); ++r) {
      weights_.col(pairs_[r].first) -= 0.5 * b_plus.col(static_cast<Eigen::Index>(r));
      weights_.col(pairs_[r].second) += 0.5 * b_plus.col(static_cast<Eigen::Index>(r));
    }
  }
  weights_transposed_ = weights_.transpose();
  offset_ = -(weights_ * anchors_.colwise().squaredNorm().transpose());
}

template <class F>
void DistanceCoupledEstimator::for_each_pair(F&& f) const {
  if (pair_set_.kind == PairSet::Kind::all) {
    const int p = anchor_count();
    Eigen::Index r = 0;
    for (int i = 0; i < p; ++i)
      for (int j = i + 1; j < p; ++j) f(r++, i, j);
    return;
  }
  for (std::size_t r = 0; r < pairs_.size(); ++r)
    f(static_cast<Eigen::Index>(r), pairs_[r].first, pairs_[r].second);
}

std::size_t DistanceCoupledEstimator::pair_count() const {
  if (pair_set_.kind != PairSet::Kind::all) return pairs_.size();
  const auto p = static_cast<std::size_t>(anchor_count());
  return p * (p - 1) / 2;
}

std::vector<std::pair<int, int>> DistanceCoupledEstimator::pairs() const {
  if (pair_set_.kind != PairSet::Kind::all) return pairs_;
  std::vector<std::pair<int, int>> out;
  out.reserve(pair_count());
  for_each_pair([&](Eigen::Index, int i, int j) { out.emplace_back(i, j); });
  return out;
}

Eigen::VectorXd DistanceCoupledEstimator::estimate(const Eigen::VectorXd& distances) const {
  if (distances.size() != anchor_count())
    throw InvalidInput("distances", value_text(anchor_count()) + " values", value_text(distances.size()));
  Eigen::VectorXd x(dimension());
  estimate(distances, x);
  return x;
}

Eigen::MatrixXd DistanceCoupledEstimator::matrix_A() const {
  Eigen::MatrixXd A(static_cast<Eigen::Index>(pair_count()), dimension());
  for_each_pair([&](Eigen::Index r, int i, int j) {
    A.row(r) = -2.0 * (anchors_.col(i) - anchors_.col(j)).transpose();
  });
  return A;
}

Eigen::VectorXd DistanceCoupledEstimator::vector_b() const {
  Eigen::VectorXd b(static_cast<Eigen::Index>(pair_count()));
  for_each_pair([&](Eigen::Index r, int i, int j) {
    b[r] = anchors_.col(i).squaredNorm() - anchors_.col(j).squaredNorm();
  });
  return b;
}

Eigen::MatrixXd DistanceCoupledEstimator::matrix_K() const {
  const Eigen::MatrixXd A = matrix_A();
  return (A.transpose() * A).ldlt().solve(A.transpose());
}

}  // namespace dcoupling
