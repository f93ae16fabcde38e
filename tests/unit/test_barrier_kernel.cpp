// The exported header's barrier filter (src/codegen/barrier_filter.h) compiled here as it is,
// in double and float, planar and spatial, against the simulator's SafetyLayer on seeded
// crowded cases for every body: the header's numbers are the simulator's (1e-9 in double,
// 1e-4 in float), nothing written twice.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <iostream>
#include <string>
#include <string_view>

#include "barrier_cases.hpp"

#define DCK_SQRT std::sqrt
#define DCK_SAFETY_NEIGHBOURS 8
namespace planar_double {
using dck_real = double;
#define DCK_DIMENSION 2
#include "../../src/codegen/barrier_filter.h"
#undef DCK_DIMENSION
}  // namespace planar_double
namespace planar_float {
using dck_real = float;
#define DCK_DIMENSION 2
#include "../../src/codegen/barrier_filter.h"
#undef DCK_DIMENSION
}  // namespace planar_float
namespace spatial_double {
using dck_real = double;
#define DCK_DIMENSION 3
#include "../../src/codegen/barrier_filter.h"
#undef DCK_DIMENSION
}  // namespace spatial_double
namespace spatial_float {
using dck_real = float;
#define DCK_DIMENSION 3
#include "../../src/codegen/barrier_filter.h"
#undef DCK_DIMENSION
}  // namespace spatial_float

namespace {

using dcoupling::AgentModel;
using dcoupling::SafetySettings;
using dcoupling::testing::BarrierCaseSet;
using dcoupling::testing::make_barrier_cases;

// One instantiation of the kernel run on every case; returns the largest |kernel - simulator|
// relative to 1 + |u_nom|, and counts the codes.
// One instantiation of the kernel run on every case: the largest |kernel - simulator| relative
// to 1 + |u_nom| over the cases whose code agrees with `reference` (when given), the codes.
template <class Real, class Config, class Body, class SafeCommand>
double largest_difference(const BarrierCaseSet& set, SafeCommand safe_command, std::vector<int>& codes,
                          const std::vector<int>* reference = nullptr) {
  const int n = set.dimension, m = set.agents;
  const auto& f = set.settings.filter;
  const auto* twice = set.model.as<dcoupling::DoubleIntegratorBody>();
  const auto* unicycle = set.model.as<dcoupling::UnicycleBody>();
  const bool di = twice != nullptr;
  Config config{};
  const double body_margin = di ? twice->max_speed / f.gamma : 0.0;
  config.distance = static_cast<Real>(2.0 * (f.radius + f.margin + body_margin));
  config.gamma = static_cast<Real>(f.gamma);
  config.tolerance = static_cast<Real>(sizeof(Real) == sizeof(float) ? 1e-5 : 1e-12);
  config.singular = config.tolerance;
  config.neighbours = f.neighbours;
  config.walls = f.has_boundary() ? 1 : 0;
  for (int r = 0; r < n && f.has_boundary(); ++r) {
    config.lower[r] = static_cast<Real>(f.lower[r]);
    config.upper[r] = static_cast<Real>(f.upper[r]);
  }
  Body body{};
  body.kind = unicycle ? 1 : di ? 2 : 0;
  body.max_speed = set.model.has_speed_limit() && !di ? static_cast<Real>(set.model.max_speed()) : 0;
  body.max_turn_rate = unicycle && std::isfinite(unicycle->max_turn_rate)
                           ? static_cast<Real>(unicycle->max_turn_rate)
                           : Real{0};
  body.offset = unicycle ? static_cast<Real>(unicycle->offset) : Real{0};
  for (int r = 0; r < n && di; ++r)
    for (int c = 0; c < n; ++c) body.damping[r][c] = static_cast<Real>(twice->damping(r, c));
  double worst = 0.0;
  std::vector<Real> own(n), known(n * m), velocities(n * m), ranges(m), command(n);
  std::vector<unsigned char> heard(m, 1);
  for (const auto& c : set.cases) {
    for (int r = 0; r < n; ++r) own[r] = static_cast<Real>(c.own[r]);
    for (int j = 0; j < m; ++j) {
      ranges[j] = static_cast<Real>(c.ranges[j]);
      for (int r = 0; r < n; ++r) {
        known[j * n + r] = static_cast<Real>(c.known(r, j));
        if (di) velocities[j * n + r] = static_cast<Real>(c.velocities(r, j));
      }
    }
    for (int r = 0; r < n; ++r) command[r] = static_cast<Real>(c.nominal[r]);
    const int code =
        safe_command(&config, &body, m, c.agent, own.data(), known.data(), di ? velocities.data() : nullptr,
                     heard.data(), ranges.data(), static_cast<Real>(std::cos(c.heading)),
                     static_cast<Real>(std::sin(c.heading)), command.data());
    codes.push_back(code);
    if (reference && (*reference)[codes.size() - 1] != code) continue;
    double difference = 0.0;
    for (int r = 0; r < n; ++r) difference += std::pow(static_cast<double>(command[r]) - c.expected[r], 2);
    worst = std::max(worst, std::sqrt(difference) / (1.0 + c.nominal.norm()));
    if (std::getenv("DEBUG_KERNEL") && std::sqrt(difference) > 1e-4)
      std::cout << "code " << code << " agent " << c.agent << " own " << c.own.transpose() << " nominal "
                << c.nominal.transpose() << " got " << command[0] << " " << command[1] << " expected "
                << c.expected.transpose() << "\n";
  }
  return worst;
}

SafetySettings crowd_settings(int dimension, bool walls, int neighbours) {
  SafetySettings s;
  s.filter.radius = 0.2;
  s.filter.gamma = 5.0;
  s.filter.margin = 0.03;
  s.filter.neighbours = neighbours;
  if (walls) {
    s.filter.lower = Eigen::VectorXd::Constant(dimension, -1.7);
    s.filter.upper = Eigen::VectorXd::Constant(dimension, 1.7);
  }
  return s;
}

AgentModel body_of(std::string_view dynamics, int dimension) {
  if (dynamics == dcoupling::UnicycleBody::name) return dcoupling::UnicycleBody{0.1, 0.8, 2.5};
  if (dynamics == dcoupling::DoubleIntegratorBody::name) {
    Eigen::MatrixXd damping = 0.5 * Eigen::MatrixXd::Identity(dimension, dimension);
    damping(0, dimension - 1) = 0.1;
    return dcoupling::DoubleIntegratorBody{damping, 0.5};
  }
  return dcoupling::SingleIntegratorBody{1.2};
}

struct Tally {
  double worst_double = 0, worst_float = 0;
  std::vector<int> codes_double, codes_float;
};

Tally run_both(const BarrierCaseSet& set) {
  Tally t;
  if (set.dimension == 2) {
    t.worst_double =
        largest_difference<double, planar_double::dck_barrier_config, planar_double::dck_barrier_body>(
            set, planar_double::dck_barrier_safe_command, t.codes_double);
    t.worst_float =
        largest_difference<float, planar_float::dck_barrier_config, planar_float::dck_barrier_body>(
            set, planar_float::dck_barrier_safe_command, t.codes_float, &t.codes_double);
  } else {
    t.worst_double =
        largest_difference<double, spatial_double::dck_barrier_config, spatial_double::dck_barrier_body>(
            set, spatial_double::dck_barrier_safe_command, t.codes_double);
    t.worst_float =
        largest_difference<float, spatial_float::dck_barrier_config, spatial_float::dck_barrier_body>(
            set, spatial_float::dck_barrier_safe_command, t.codes_float, &t.codes_double);
  }
  return t;
}

void expect_header_is_the_simulator(std::string_view dynamics, int dimension, bool walls, int neighbours) {
  const BarrierCaseSet set = make_barrier_cases(crowd_settings(dimension, walls, neighbours),
                                                body_of(dynamics, dimension), dimension, 9, 60, 2029);
  const Tally t = run_both(set);
  const std::string what = std::string(dynamics) + " " + std::to_string(dimension) + "-D walls " +
                           std::to_string(walls) + " k " + std::to_string(neighbours);
  int count[3] = {0, 0, 0}, disagreements = 0;
  for (std::size_t c = 0; c < t.codes_double.size(); ++c) {
    ++count[t.codes_double[c]];
    disagreements += t.codes_float[c] != t.codes_double[c];
  }
  if (std::getenv("DCOUPLING_TEST_VERBOSE"))
    std::cout << what << ": unconstrained " << count[0] << ", constrained " << count[1] << ", infeasible "
              << count[2] << "; float's code differs " << disagreements << "; largest difference "
              << t.worst_double << " (double), " << t.worst_float << " (float)\n";
  EXPECT_LE(t.worst_double, 1e-9) << what;
  EXPECT_LE(t.worst_float, 1e-4) << what;
  // The cases exercise the filter: many agents constrained, some infeasible or unconstrained.
  const int total = static_cast<int>(set.cases.size());
  EXPECT_GT(count[1], total / 4) << what;
  EXPECT_GT(count[0] + count[2], 0) << what;
  // Float may call a QP whose feasible set is a sliver (within rounding) infeasible, or the
  // reverse: at most 1 case in 200.
  EXPECT_LE(disagreements, total / 200) << what;
}

}  // namespace

TEST(BarrierKernel, SingleIntegratorHeaderIsTheSimulatorsFilter) {
  for (int n : {2, 3})
    for (bool walls : {false, true})
      expect_header_is_the_simulator(dcoupling::SingleIntegratorBody::name, n, walls, 4);
}

TEST(BarrierKernel, UnicycleHeaderIsTheSimulatorsFilterWithItsLimits) {
  for (bool walls : {false, true}) expect_header_is_the_simulator(dcoupling::UnicycleBody::name, 2, walls, 3);
}

TEST(BarrierKernel, DoubleIntegratorHeaderIsTheSimulatorsLookAheadFilter) {
  for (int n : {2, 3}) expect_header_is_the_simulator(dcoupling::DoubleIntegratorBody::name, n, true, 8);
}

TEST(BarrierKernel, NeighboursBeyondTheNearestKAreNotConstrained) {
  // Agent 0 at the origin heading right at a wall of others: with k = 1 only the nearest row
  // exists, so a far agent on the path does not slow it; with k = 2 it does.
  using namespace planar_double;
  dck_barrier_config c{};
  c.distance = 0.4;
  c.gamma = 5.0;
  c.tolerance = 1e-12;
  c.singular = 1e-12;
  const double own[2] = {0, 0};
  const double known[6] = {0, 0, 0, 1.0, 0.6, 0};  // agent 1 above (1 m), agent 2 ahead (0.6 m)
  double u1[2] = {1.0, 2.0}, u2[2] = {1.0, 2.0};
  c.neighbours = 1;
  // k = 1: agent 2 (0.6 m) is the nearest; agent 1 (1 m) is left out, so u_y stays.
  EXPECT_EQ(dck_barrier_filter(&c, 3, 0, own, known, nullptr, nullptr, nullptr, u1), 1);
  // h = 0.36 - 0.16 = 0.2; the row -2 e^T u <= (gamma / 2) h with e = (-0.6, 0): 1.2 u_x <= 0.5.
  EXPECT_NEAR(u1[0], 0.5 / 1.2, 1e-15);
  EXPECT_EQ(u1[1], 2.0);
  c.neighbours = 2;
  EXPECT_EQ(dck_barrier_filter(&c, 3, 0, own, known, nullptr, nullptr, nullptr, u2), 1);
  // Agent 1: h = 1 - 0.16 = 0.84, row 2 u_y <= 2.1: u_y = 1.05; agent 2's row as before.
  EXPECT_NEAR(u2[0], 0.5 / 1.2, 1e-15);
  EXPECT_NEAR(u2[1], 1.05, 1e-15);
}

TEST(BarrierKernel, MeasuredRangeSetsTheLengthAndInfeasibleHolds) {
  using namespace planar_double;
  dck_barrier_config c{};
  c.distance = 0.4;
  c.gamma = 5.0;
  c.tolerance = 1e-12;
  c.singular = 1e-12;
  c.neighbours = 4;
  const double own[2] = {0, 0}, known[4] = {0, 0, 1.0, 0};
  const double ranges[2] = {0, 0.5};
  const unsigned char heard[2] = {0, 1};
  double u[2] = {1.0, 0};
  // The broadcast says 1 m, the range 0.5 m: e = (-0.5, 0), h = 0.25 - 0.16 = 0.09, u_x <= 0.225.
  EXPECT_EQ(dck_barrier_filter(&c, 2, 0, own, known, nullptr, heard, ranges, u), 1);
  EXPECT_NEAR(u[0], 2.5 * 0.09, 1e-15);
  // Too close to another (h < 0: 0.6 u_x <= 2.5 (0.09 - 0.16), u_x <= -0.29) with the wall at
  // the disc's edge behind (-u_x <= 5 (0 + 0.2 - 0.2) = 0): no u meets both -> the zero command.
  c.walls = 1;
  c.lower[0] = -0.2;
  c.lower[1] = -5;
  c.upper[0] = 5;
  c.upper[1] = 5;
  const double squeezed[4] = {0, 0, 0.3, 0};
  double v[2] = {0.0, 1.0};
  EXPECT_EQ(dck_barrier_filter(&c, 2, 0, own, squeezed, nullptr, nullptr, nullptr, v), 2);
  EXPECT_EQ(v[0], 0.0);
  EXPECT_EQ(v[1], 0.0);
}
