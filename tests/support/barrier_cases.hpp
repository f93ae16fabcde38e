#pragma once
// Seeded cases for the exported barrier filter (src/codegen/barrier_filter.h): crowded agents,
// estimates and broadcasts off the truth, walls, every body, and the answer of the simulator's
// own SafetyLayer (sim/safety.hpp) for each: the oracle the header must match (1e-9 in double,
// 1e-4 in float). Ranges are exact (noise none), so the layer's measured range is |p_i - p_j|.
#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <vector>

#include "dcoupling/core/random.hpp"
#include "dcoupling/sim/safety.hpp"

namespace dcoupling::testing {

struct BarrierCase {
  int agent = 0;
  Eigen::VectorXd own;         ///< the agent's estimate of its ranging point
  Eigen::MatrixXd known;       ///< n x m: the points as the agent knows them (its own column unused)
  Eigen::MatrixXd velocities;  ///< n x m (double integrator; else empty)
  Eigen::VectorXd ranges;      ///< m: its measured range to each
  Eigen::VectorXd nominal;     ///< the law's command
  double heading = 0.0;        ///< unicycle
  Eigen::VectorXd expected;    ///< the simulator's filtered command
};

struct BarrierCaseSet {
  SafetySettings settings;
  AgentModel model;
  int dimension = 2, agents = 0;
  std::vector<BarrierCase> cases;
};

// `groups` crowds of `agents` (at 0.45 m spacing on average, radius 0.2: rows are active);
// every agent of each crowd is one case.
inline BarrierCaseSet make_barrier_cases(const SafetySettings& settings, const AgentModel& model,
                                         int dimension, int agents, int groups, std::uint64_t seed) {
  BarrierCaseSet set{settings, model, dimension, agents, {}};
  const int n = dimension, m = agents;
  const bool unicycle = model.as<UnicycleBody>() != nullptr;
  const bool di = model.as<DoubleIntegratorBody>() != nullptr;
  Rng rng(seed, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(m)});
  const double side = 0.45 * std::pow(static_cast<double>(m), 1.0 / n);
  for (int g = 0; g < groups; ++g) {
    Eigen::MatrixXd points(n, m), own(n, m), known(n, m), nominal(n, m),
        states(unicycle ? 3
               : di     ? 2 * n
                        : n,
               m);
    Eigen::MatrixXd velocities = Eigen::MatrixXd::Zero(n, m);
    for (int k = 0; k < m; ++k)
      for (int r = 0; r < n; ++r) {
        points(r, k) = side * rng.uniform(-1, 1);
        own(r, k) = points(r, k) + 0.02 * rng.uniform(-1, 1);
        known(r, k) = points(r, k) + 0.03 * rng.uniform(-1, 1);
        nominal(r, k) = rng.uniform(-1.5, 1.5);
        if (di) velocities(r, k) = rng.uniform(-0.4, 0.4);
      }
    // A broadcast that never came (the agent does not know where that one is).
    if (m > 3 && g % 5 == 1) known(0, 1) = std::numeric_limits<double>::quiet_NaN();
    states.topRows(n) = points;
    if (unicycle) states.row(2) = Eigen::RowVectorXd::NullaryExpr(m, [&] { return rng.uniform(-3.1, 3.1); });
    if (di) states.bottomRows(n) = velocities;
    SafetyLayer layer(settings, model, NoiseModel{}, n, m, seed);
    Eigen::MatrixXd filtered = nominal;
    layer.filter(states, points, own, known, nullptr, filtered);
    for (int k = 0; k < m; ++k) {
      BarrierCase c;
      c.agent = k;
      c.own = own.col(k);
      c.known = known;
      if (di) c.velocities = velocities;
      c.ranges.resize(m);
      for (int j = 0; j < m; ++j) c.ranges[j] = (points.col(k) - points.col(j)).norm();
      c.nominal = nominal.col(k);
      if (unicycle) c.heading = states(2, k);
      c.expected = filtered.col(k);
      set.cases.push_back(std::move(c));
    }
  }
  return set;
}

}  // namespace dcoupling::testing
