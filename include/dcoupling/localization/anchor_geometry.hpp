#pragma once
/// How well a set of anchors pins a position down: their spread along each principal axis.
///
/// The distance-coupled estimate divides by the anchor scatter S (docs/theory.md §2.2, the
/// all-pairs centred form), so a direction in which the anchors barely spread is one in which
/// range noise is amplified by roughly extent / spread; for exactly coplanar 3-D anchors the
/// coordinate along the normal is not observable at all (a point and its mirror image in
/// the anchor plane have the same ranges).
#include <Eigen/Core>
#include <string>

namespace dcoupling {

struct AnchorGeometry {
  int dimension = 0;
  int anchor_count = 0;
  /// RMS spread of the anchors about their centroid along each principal axis, largest
  /// first (length = dimension, units of the anchors).
  Eigen::VectorXd principal_spread;
  /// Unit vector of the axis of least spread (the plane normal for nearly coplanar 3-D anchors).
  Eigen::VectorXd thinnest_direction;
  /// Smallest over largest principal spread, in [0, 1]; 0 for affinely dependent anchors.
  double flatness = 0.0;
};

/// anchors: n x p, one anchor per column. Needs no minimum count (fewer than n + 1 anchors
/// simply give flatness 0).
AnchorGeometry analyze_anchor_geometry(const Eigen::MatrixXd& anchors);

/// True when the anchors do not span their dimension well enough to locate in it:
/// fewer than n + 1 of them, or flatness below `min_flatness`.
bool is_degenerate(const AnchorGeometry& geometry, double min_flatness);

/// One sentence saying what is degenerate and what cannot be observed, e.g.
/// "8 anchors nearly coplanar (spread 0.0013 out of their plane vs 3 in it, flatness 0.00043
/// < 0.05): the coordinate along the plane normal [0, 0, 1] is not observable from ranges".
std::string explain_degeneracy(const AnchorGeometry& geometry, double min_flatness);

}  // namespace dcoupling
