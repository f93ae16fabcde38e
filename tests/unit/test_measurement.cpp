// Range measurement models: measure_agent_distances against a one-line-per-range oracle
// (|x_k - x_j| + one draw, in index order, none for the agent itself), bit for bit.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

#include "dcoupling/sim/measurement.hpp"
#include "eigen_testing.hpp"

using namespace dcoupling;
using dcoupling::testing::random_matrix;

namespace {

Eigen::VectorXd oracle_distances(const Eigen::MatrixXd& X, Eigen::Index k, const NoiseModel& noise,
                                 Rng& rng) {
  Eigen::VectorXd d(X.cols());
  for (Eigen::Index j = 0; j < X.cols(); ++j)
    d[j] = j == k ? 0.0 : (X.col(k) - X.col(j)).norm() + noise.sample(rng);
  return d;
}

}  // namespace

TEST(Measurement, AgentDistancesMatchTheOracleBitForBit) {
  Rng cases(2026, {1});
  int compared = 0;
  for (int n : {1, 2, 3, 4}) {
    for (int m : {1, 2, 5, 17}) {
      const Eigen::MatrixXd X = random_matrix(cases, n, m, 50.0);
      for (const NoiseModel& noise :
           {NoiseModel::exact(), NoiseModel::uniform(0.7), NoiseModel::gaussian(0.3)}) {
        for (Eigen::Index k : {Eigen::Index{0}, Eigen::Index{m / 2}, Eigen::Index{m - 1}}) {
          Rng rng(9, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(m),
                      static_cast<std::uint64_t>(k)});
          Rng oracle_rng = rng;
          Eigen::VectorXd d(m);
          measure_agent_distances(X, k, noise, rng, d);
          const Eigen::VectorXd expected = oracle_distances(X, k, noise, oracle_rng);
          for (Eigen::Index j = 0; j < m; ++j) {
            EXPECT_EQ(std::bit_cast<std::uint64_t>(d[j]), std::bit_cast<std::uint64_t>(expected[j]))
                << "n=" << n << " m=" << m << " k=" << k << " j=" << j << " " << noise.name() << ": " << d[j]
                << " vs " << expected[j];
            ++compared;
          }
          // Same number of draws: both generators are in the same state afterwards.
          EXPECT_EQ(rng.next(), oracle_rng.next())
              << "n=" << n << " m=" << m << " k=" << k << " " << noise.name();
        }
      }
    }
  }
  EXPECT_EQ(compared, 4 * (1 + 2 + 5 + 17) * 3 * 3);
}

TEST(Measurement, OwnDistanceIsExactlyZeroOthersAreEuclidean) {
  Rng rng(3, {});
  const Eigen::MatrixXd X = random_matrix(rng, 2, 9, 10.0);
  Eigen::VectorXd d(9);
  measure_agent_distances(X, 4, NoiseModel::exact(), rng, d);
  EXPECT_EQ(d[4], 0.0);
  for (int j = 0; j < 9; ++j) {
    if (j == 4) continue;
    EXPECT_NEAR(d[j], (X.col(4) - X.col(j)).norm(), 1e-12 * d[j]);
  }
}

// The run-time chosen square root (AVX-512, AVX or SSE2 here) against std::sqrt, bit for bit,
// for every length up to three vectors of 8 plus a tail, over values that reach each lane:
// zero, subnormals, huge, infinity, NaN and seeded random squared distances.
TEST(SqrtInPlace, EveryLengthAndLaneIsStdSqrtBitForBit) {
  Rng rng(7, {0});
  const double specials[] = {0.0, 4.9e-324, 2.2e-308, 1.0, 2.0, 1e308, std::numeric_limits<double>::infinity(),
                             std::numeric_limits<double>::quiet_NaN()};
  for (Eigen::Index count = 0; count <= 27; ++count) {
    Eigen::VectorXd values(count), expected(count);
    for (Eigen::Index i = 0; i < count; ++i) {
      const double u = rng.uniform(0.0, 1e4);
      values[i] = (i % 5 == 3) ? specials[static_cast<std::size_t>(i / 5) % 8] : u * u;
      expected[i] = std::sqrt(values[i]);
    }
    sqrt_in_place(values.data(), count);
    for (Eigen::Index i = 0; i < count; ++i) {
      EXPECT_EQ(std::bit_cast<std::uint64_t>(values[i]), std::bit_cast<std::uint64_t>(expected[i])) << "count " << count << ", entry " << i << ": " << values[i] << " vs "
                                     << expected[i];
    }
  }
}

// The blocked uniform noise (AVX-512 here) against the one-draw-per-range loop it replaces:
// the same bits in every entry and the generator left in the same state, for every length
// across the 8-lane vectors and the 64-draw blocks.
TEST(UniformNoise, EveryLengthIsTheScalarLoopBitForBitAndLeavesTheSameState) {
  for (Eigen::Index count = 0; count <= 140; ++count) {
    Rng blocked(11, {static_cast<std::uint64_t>(count)}), scalar = blocked;
    Rng values(3, {static_cast<std::uint64_t>(count)});
    Eigen::VectorXd d(count), expected(count);
    for (Eigen::Index j = 0; j < count; ++j) d[j] = expected[j] = values.uniform(0.0, 30.0);
    const double lo = -0.1 * (1 + count % 3), hi = 0.3;
    add_uniform_noise(blocked, lo, hi, d.data(), count);
    for (Eigen::Index j = 0; j < count; ++j) expected[j] += scalar.uniform(lo, hi);
    for (Eigen::Index j = 0; j < count; ++j)
      ASSERT_EQ(std::bit_cast<std::uint64_t>(d[j]), std::bit_cast<std::uint64_t>(expected[j]))
          << "count " << count << ", entry " << j << ": " << d[j] << " vs " << expected[j];
    EXPECT_EQ(blocked.next(), scalar.next()) << "count " << count;
  }
}
