#include "dcoupling/localization/anchor_geometry.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <sstream>

namespace dcoupling {

AnchorGeometry analyze_anchor_geometry(const Eigen::MatrixXd& anchors) {
  AnchorGeometry g;
  g.dimension = static_cast<int>(anchors.rows());
  g.anchor_count = static_cast<int>(anchors.cols());
  const int n = g.dimension;
  g.principal_spread = Eigen::VectorXd::Zero(n);
  g.thinnest_direction = Eigen::VectorXd::Zero(n);
  if (n == 0 || g.anchor_count == 0 || !anchors.allFinite()) return g;
  const Eigen::MatrixXd centred = anchors.colwise() - anchors.rowwise().mean();
  const Eigen::MatrixXd scatter = centred * centred.transpose() / static_cast<double>(g.anchor_count);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(scatter);
  // Eigenvalues come in increasing order; report largest first.
  for (int i = 0; i < n; ++i) g.principal_spread[i] = std::sqrt(std::max(0.0, eig.eigenvalues()[n - 1 - i]));
  g.thinnest_direction = eig.eigenvectors().col(0);
  // A sign convention so the reported normal is reproducible: largest component positive.
  Eigen::Index largest = 0;
  g.thinnest_direction.cwiseAbs().maxCoeff(&largest);
  if (g.thinnest_direction[largest] < 0) g.thinnest_direction = -g.thinnest_direction;
  const double widest = g.principal_spread[0];
  g.flatness = widest > 0 ? g.principal_spread[n - 1] / widest : 0.0;
  return g;
}

bool is_degenerate(const AnchorGeometry& geometry, double min_flatness) {
  return geometry.anchor_count < geometry.dimension + 1 || !(geometry.flatness >= min_flatness);
}

std::string explain_degeneracy(const AnchorGeometry& g, double min_flatness) {
  std::ostringstream os;
  os.precision(3);
  const int n = g.dimension;
  if (g.anchor_count < n + 1) {
    // Read after "got" or after "anchors [..]:" in the callers' messages.
    os << "only " << g.anchor_count << " anchor" << (g.anchor_count == 1 ? "" : "s") << " (locating in " << n
       << "-D needs at least n + 1 = " << n + 1 << " anchors that are not affinely dependent)";
    return os.str();
  }
  const char* shape = n == 3 ? "coplanar" : n == 2 ? "collinear" : "affinely dependent";
  const char* plane = n == 3 ? "plane" : n == 2 ? "line" : "subspace";
  const char* axis = n == 3 ? "plane normal" : n == 2 ? "line normal" : "thinnest axis";
  os << g.anchor_count << " anchors " << (g.flatness > 0 ? "nearly " : "") << shape << " (spread "
     << g.principal_spread[n - 1] << " out of their " << plane << " vs " << g.principal_spread[0]
     << " in it, flatness " << g.flatness << " < " << min_flatness << "): the coordinate along the " << axis
     << " [";
  for (int i = 0; i < n; ++i)
    os << (i ? ", " : "") << (std::round(g.thinnest_direction[i] * 1000) / 1000 + 0.0);  // + 0.0: no "-0"
  os << "] is not observable from ranges to them (a point and its mirror image in the " << plane
     << " have the same ranges)";
  return os.str();
}

}  // namespace dcoupling
