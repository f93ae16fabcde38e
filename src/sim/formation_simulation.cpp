#include "dcoupling/sim/formation_simulation.hpp"

#include "dcoupling/sim/formation_loop.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"
#include "dcoupling/sim/integrator.hpp"
#include "dcoupling/sim/schedule.hpp"

namespace dcoupling {

void measured_formation_estimates(const FormationEstimator& formation, const Eigen::MatrixXd& positions,
                                  const NoiseModel& noise, Rng* rngs, FormationWorkspace& ws,
                                  Eigen::MatrixXd& estimates_out) noexcept {
  DCOUPLING_CHECK_ARGUMENT_SHAPE(positions, formation.dimension(), formation.agent_count());
  DCOUPLING_CHECK_ARGUMENT_SHAPE(estimates_out, formation.dimension(), formation.agent_count());
  const Eigen::Index m = positions.cols();
  Eigen::Index k = 0;
  // Uniform noise for 8 agents at a time, their generators side by side in SIMD lanes (the
  // draws of one generator are a chain; 8 chains run in the time of one): the same bits.
  if (noise.kind == NoiseModel::Kind::uniform && !noise.is_exact() && uniform_noise_lanes_available() &&
      ws.noise_lanes.size() >= 8 * (m - 1)) {
    for (; k + 8 <= m; k += 8) {
      draw_uniform_noise_lanes(rngs + k, -noise.magnitude, noise.magnitude, ws.noise_lanes.data(), m - 1);
      for (Eigen::Index r = 0; r < 8; ++r) {
        measure_agent_distances_drawn(positions, k + r, noise, rngs[k + r], ws.noise_lanes.data() + r, 8,
                                      ws.distances);
        formation.estimate_agent(ws.distances, estimates_out.col(k + r));
      }
    }
  }
  for (; k < m; ++k) {
    measure_agent_distances(positions, k, noise, rngs[k], ws.distances);
    formation.estimate_agent(ws.distances, estimates_out.col(k));
  }
}

void measured_formation_estimates(const FormationEstimator& formation, const RangeSubsetEstimator& subsets,
                                  const Eigen::MatrixXd& positions, const NoiseModel& noise, Rng* rngs,
                                  FormationWorkspace& ws, RangeSubsetWorkspace& subset_ws,
                                  Eigen::MatrixXd& estimates_out) noexcept {
  DCOUPLING_CHECK_ARGUMENT_SHAPE(positions, formation.dimension(), formation.agent_count());
  DCOUPLING_CHECK_ARGUMENT_SHAPE(estimates_out, formation.dimension(), formation.agent_count());
  DCOUPLING_CHECK_ARGUMENT_SIZE(subsets.anchor_count(), formation.agent_count());
  static_cast<void>(formation);  // read by the checks alone (compiled out with NDEBUG)
  // The measurement lists the lost ranges (in subset_ws.missing) and leaves their entries as
  // measured, not NaN: the estimate sums over every entry and takes the listed ones out.
  int* const lost = subset_ws.missing.data();
  for (Eigen::Index k = 0; k < positions.cols(); ++k) {
    const Eigen::Index count =
        measure_agent_distances(positions, k, noise, rngs[k], ws.distances, lost, /*mark_lost=*/false);
    subsets.estimate(ws.distances, std::span<const int>(lost, static_cast<std::size_t>(count)), subset_ws,
                     estimates_out.col(k));  // false: column k held
  }
}

FormationResult simulate_formation(const FormationProblem& problem, const Eigen::MatrixXd& start,
                                   const SimulationOptions& options, std::uint64_t seed,
                                   FormationObserver* observer, FormationControlLink* link) {
  return formation_loop_detail::simulate_group(problem, start, options, seed, observer, link);
}

}  // namespace dcoupling
