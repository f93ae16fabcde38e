#pragma once
// The two formation laws as tests that run both pick them: by name, with their gains.
#include <Eigen/Core>
#include <array>
#include <string_view>

#include "dcoupling/control/formation_laws.hpp"

namespace dcoupling::testing {

inline constexpr std::array<std::string_view, 2> kBothLaws = {DistanceCoupledFormation::name,
                                                              GradientFormation::name};

/// The law called `name`: distance-coupled with gain C over all pairs, or gradient with gain k.
inline FormationLawParameters law_named(std::string_view name, const Eigen::MatrixXd& C, double k) {
  if (name == GradientFormation::name) return GradientParameters{k, {}};
  return DistanceCoupledParameters{C, PairSet::all_pairs()};
}

/// Exact ranges that still go through the measured path (b): every range an NLOS outlier of
/// excess U[0, 0] = 0, so the simulator cannot take the affine path (c) (NoiseModel::is_ideal
/// is false) yet each agent sees the true distances. The draws change nothing else.
inline NoiseModel exact_ranges_measured_per_agent() {
  NoiseModel noise;
  noise.outlier_probability = 1.0;
  return noise;
}

/// The distance-coupled parameters of a scenario built with law_named (to edit its gain or pairs).
inline DistanceCoupledParameters& distance_coupled(FormationLawParameters& law) {
  return std::get<DistanceCoupledParameters>(law);
}

}  // namespace dcoupling::testing
