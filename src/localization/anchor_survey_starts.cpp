// The survey's starting points: candidate anchors (the prior, or classical MDS on distances
// bounded through the tag positions), the positions fixed from each by the single-epoch
// localizer, and the gauge frame the solvers work in.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "anchor_survey_solve.hpp"

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/localization/range_localizer.hpp"

namespace dcoupling::detail {
namespace {

/// Classical MDS: d coordinates whose distances best match `distance` (p x p).
Eigen::MatrixXd classical_mds(const Eigen::MatrixXd& distance, int d) {
  const auto p = distance.rows();
  const Eigen::MatrixXd centering =
      Eigen::MatrixXd::Identity(p, p) - Eigen::MatrixXd::Constant(p, p, 1.0 / p);
  const Eigen::MatrixXd gram = -0.5 * centering * distance.array().square().matrix() * centering;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(gram);
  Eigen::MatrixXd x(d, p);
  for (int k = 0; k < d; ++k) {
    const auto col = p - 1 - k;  // eigenvalues ascending
    x.row(k) = std::sqrt(std::max(eig.eigenvalues()[col], 0.0)) * eig.eigenvectors().col(col).transpose();
  }
  return x;
}

/// The rigid motion (with a reflection if needed) that puts anchor 0 at the origin, anchor 1
/// on +x, anchor 2 on the +y side (3-D: in z = 0, anchor 3 on the +z side). Applied to
/// anchors and positions together. Throws when the gauge anchors are degenerate.
/// With a prior, no reflection: the prior's handedness is kept for the proper alignment.
void to_gauge(Eigen::MatrixXd& anchors, Eigen::MatrixXd& positions, bool reflect) {
  const auto d = anchors.rows();
  const Eigen::VectorXd origin = anchors.col(0);
  anchors.colwise() -= origin;
  positions.colwise() -= origin;
  const double scale = std::max(1e-9, anchors.colwise().norm().maxCoeff());
  Eigen::MatrixXd frame(d, d);  // rows: the new axes
  const Eigen::VectorXd e1 = anchors.col(1);
  if (e1.norm() < 1e-6 * scale)
    throw InvalidInput("anchor", {1}, "apart from anchor 0 to fix the frame", "the same place");
  frame.row(0) = e1.normalized().transpose();
  Eigen::VectorXd e2 =
      anchors.col(2) - anchors.col(2).dot(frame.row(0).transpose()) * frame.row(0).transpose();
  if (e2.norm() < 1e-6 * scale)
    throw InvalidInput("anchor", {2}, "off the line through anchors 0 and 1 to fix the frame",
                       "it on the line");
  if (d == 2) {
    frame.row(1) << -frame(0, 1), frame(0, 0);  // +90 degrees: a proper rotation
  } else {
    frame.row(1) = e2.normalized().transpose();
    const Eigen::Vector3d a = frame.row(0).transpose(), b = frame.row(1).transpose();
    frame.row(2) = a.cross(b).transpose();
  }
  anchors = frame * anchors;
  positions = frame * positions;
  if (reflect && d == 2 && anchors(1, 2) < 0) {
    anchors.row(1) *= -1.0;
    positions.row(1) *= -1.0;
  }
  if (reflect && d == 3 && anchors.cols() > 3 && anchors(2, 3) < 0) {
    anchors.row(2) *= -1.0;
    positions.row(2) *= -1.0;
  }
  // Exactly on the gauge (rounding leaves 1e-16s), as the solve then holds them.
  anchors.col(0).setZero();
  anchors.col(1).tail(d - 1).setZero();
  if (d == 3) anchors(2, 2) = 0.0;
}

/// A range's horizontal part, for the linear starts.
double horizontal_range(double r, double dz) { return std::sqrt(std::max(r * r - dz * dz, 0.0)); }

}  // namespace

/// The candidate starting anchors: the prior, or classical MDS on anchor-to-anchor distances
/// measured where there are some and else bounded by the triangle inequality through each
/// tag position (its upper bound, the mean of the bounds, its lower bound).
std::vector<Eigen::MatrixXd> candidate_starts(const SurveyContext& s) {
  const SurveyProblem& problem = s.problem;
  const SurveyLayout& layout = s.layout;
  const int d = s.d, p = s.p, m = s.m;
  std::vector<Eigen::MatrixXd> starts;
  if (problem.prior) {
    starts.push_back(*problem.prior);
    return starts;
  }
  Eigen::MatrixXd lower = Eigen::MatrixXd::Zero(p, p);
  Eigen::MatrixXd upper = Eigen::MatrixXd::Constant(p, p, std::numeric_limits<double>::infinity());
  std::vector<double> at(static_cast<std::size_t>(p));
  std::vector<int> present;
  for (int k = 0; k < m; ++k) {
    if (!layout.included[k]) continue;
    present.clear();
    for (int i = layout.position_begin[k]; i < layout.position_begin[k + 1]; ++i) {
      const SurveyRange& r = problem.ranges[layout.by_position[i]];
      at[r.anchor] = horizontal_range(r.range, s.dz);
      present.push_back(r.anchor);
    }
    for (int a : present)
      for (int b : present) {
        if (a >= b) continue;
        lower(a, b) = std::max(lower(a, b), std::abs(at[a] - at[b]));
        upper(a, b) = std::min(upper(a, b), at[a] + at[b]);
      }
  }
  double largest = 0;
  for (int a = 0; a < p; ++a)
    for (int b = a + 1; b < p; ++b)
      if (std::isfinite(upper(a, b))) largest = std::max(largest, upper(a, b));
  Eigen::MatrixXd measured = Eigen::MatrixXd::Constant(p, p, -1.0);
  for (const AnchorToAnchorRange& r : problem.anchor_ranges) {
    measured(std::min(r.first, r.second), std::max(r.first, r.second)) = r.range;
  }
  for (double mix : {1.0, 0.5, 0.0}) {  // upper bound, mean, lower bound
    Eigen::MatrixXd distance = Eigen::MatrixXd::Zero(p, p);
    for (int a = 0; a < p; ++a)
      for (int b = a + 1; b < p; ++b) {
        double value = measured(a, b);
        if (value < 0)
          value = std::isfinite(upper(a, b)) ? mix * upper(a, b) + (1 - mix) * lower(a, b) : largest;
        distance(a, b) = distance(b, a) = value;
      }
    starts.push_back(classical_mds(distance, d));
  }
  return starts;
}

/// Every tag position by the robust single-epoch fix from `anchors`; where there is none,
/// `positions` keeps what it held.
void fix_positions(const SurveyContext& s, const Eigen::MatrixXd& anchors, Eigen::MatrixXd& positions) {
  const SurveyLayout& layout = s.layout;
  std::vector<RangeMeasurement> epoch;
  try {
    LocalizerOptions lo;
    lo.min_flatness = 0.0;
    RangeLocalizer localizer(anchors, lo);
    for (int k = 0; k < s.m; ++k) {
      if (!layout.included[k]) continue;
      if (s.options.cancelled()) break;  // a robust fix from poor starts can take milliseconds
      epoch.clear();
      for (int i = layout.position_begin[k]; i < layout.position_begin[k + 1]; ++i) {
        const SurveyRange& r = s.problem.ranges[layout.by_position[i]];
        epoch.push_back({r.anchor, horizontal_range(r.range, s.dz)});
      }
      bool duplicate = false;
      std::uint64_t mask = 0;
      for (const auto& e : epoch) {
        if (mask >> e.anchor & 1U) duplicate = true;
        mask |= std::uint64_t{1} << e.anchor;
      }
      if (duplicate || s.p > kMaxLocalizerAnchors) continue;
      const LocateResult fix = localizer.locate(epoch);
      if (fix.status == LocateStatus::located && fix.linear.allFinite()) positions.col(k) = fix.linear;
    }
  } catch (const InvalidInput&) {
    // A degenerate start (MDS collapsed): positions at the centroid; the solve may still recover.
  }
}

/// Each candidate's anchors with the positions fixed from them, in the gauge frame: the
/// solver's starts.
std::vector<SurveyStart> gauged_starts(const SurveyContext& s, const std::vector<Eigen::MatrixXd>& starts) {
  std::vector<SurveyStart> solved;
  for (const Eigen::MatrixXd& start_anchors : starts) {
    Eigen::MatrixXd anchors = start_anchors;
    Eigen::MatrixXd positions = anchors.rowwise().mean().replicate(1, s.m);
    fix_positions(s, anchors, positions);
    to_gauge(anchors, positions, !s.problem.prior.has_value());
    SurveyStart start;
    start.anchors.assign(anchors.data(), anchors.data() + anchors.size());
    start.positions.assign(positions.data(), positions.data() + positions.size());
    solved.push_back(std::move(start));
  }
  return solved;
}

}  // namespace dcoupling::detail
