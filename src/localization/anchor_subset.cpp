#include "anchor_subset.hpp"

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"
#include "dcoupling/estimation/distance_coupled_estimator.hpp"
#include "dcoupling/localization/anchor_geometry.hpp"

namespace dcoupling::detail {

std::string mask_to_list(std::uint64_t mask) {
  std::string s;
  for (int i = 0; i < 64; ++i)
    if (mask >> i & 1U) s += (s.empty() ? "" : ", ") + value_text(i);
  return "[" + s + "]";
}

SubsetEstimator subset_estimator(const Eigen::MatrixXd& solve_anchors, std::span<const int> members,
                                 std::uint64_t mask, double min_flatness) {
  SubsetEstimator subset;
  Eigen::MatrixXd chosen(solve_anchors.rows(), static_cast<Eigen::Index>(members.size()));
  for (std::size_t j = 0; j < members.size(); ++j)
    chosen.col(static_cast<Eigen::Index>(j)) = solve_anchors.col(members[j]);
  const AnchorGeometry g = analyze_anchor_geometry(chosen);
  if (is_degenerate(g, min_flatness)) {
    subset.degenerate_reason = "anchors " + mask_to_list(mask) + ": " + explain_degeneracy(g, min_flatness);
    return subset;
  }
  try {
    const DistanceCoupledEstimator estimator(chosen);
    subset.weights = estimator.squared_distance_weights();
    subset.offset = estimator.offset();
  } catch (const InvalidInput& e) {
    subset.degenerate_reason = "anchors " + mask_to_list(mask) + ": " + e.what();
  }
  return subset;
}

}  // namespace dcoupling::detail
