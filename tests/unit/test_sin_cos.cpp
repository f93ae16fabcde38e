// core/sin_cos.hpp: the branch-free sin/cos the unicycle group step vectorises, against
// std::sin/std::cos (glibc's, within 1 ulp of the exact values) in units in the last place, over seeded
// random angles and the edge cases of the range reduction.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "dcoupling/control/agent_model.hpp"
#include "dcoupling/core/sin_cos.hpp"

using namespace dcoupling;

namespace {

// The bound the header states: within 1 ulp of std:: for |x| <= kSinCosLimit (measured: 1;
// the bound was 2 with the Taylor polynomials, which measured 1 too).
constexpr double kMaxUlp = 1.0;
// And most results are glibc's to the bit (measured: 96.6% over the random angles below);
// a polynomial or a reduction that loses a few bits still passes kMaxUlp but not this.
constexpr double kMinExactShare = 0.95;

// |got - want| in units of the last place of want (0 when equal, including signed zeros).
double ulp_error(double got, double want) {
  if (got == want && std::signbit(got) == std::signbit(want)) return 0.0;
  if (want == 0.0) return std::numeric_limits<double>::infinity();
  const double ulp = std::nextafter(std::abs(want), std::numeric_limits<double>::infinity()) - std::abs(want);
  return std::abs(got - want) / ulp;
}

struct Worst {
  double sin_ulp = 0.0, cos_ulp = 0.0, sin_at = 0.0, cos_at = 0.0;
  long count = 0, exact = 0;  // results (sin and cos each), and those with std::'s bits
  void add(double x) {
    double s, c;
    sin_cos_reduced(x, s, c);
    const double es = ulp_error(s, std::sin(x)), ec = ulp_error(c, std::cos(x));
    if (es > sin_ulp) sin_ulp = es, sin_at = x;
    if (ec > cos_ulp) cos_ulp = ec, cos_at = x;
    count += 2;
    exact += (es == 0.0) + (ec == 0.0);
  }
  double exact_share() const { return static_cast<double>(exact) / static_cast<double>(count); }
};

}  // namespace

TEST(SinCos, WithinOneUlpOfStdOverSeededRandomAnglesUpToTheLimit) {
  for (const double range : {0.7853981633974483, 4.0, 100.0, 1e4, kSinCosLimit}) {
    std::mt19937_64 rng(20261215);
    std::uniform_real_distribution<double> angle(-range, range);
    Worst worst;
    for (int i = 0; i < 200000; ++i) worst.add(angle(rng));
    std::printf("|x| <= %g: max error sin %.2f ulp (x = %.17g), cos %.2f ulp (x = %.17g), %.2f%% exact\n",
                range, worst.sin_ulp, worst.sin_at, worst.cos_ulp, worst.cos_at, 100.0 * worst.exact_share());
    EXPECT_LE(worst.sin_ulp, kMaxUlp) << "range " << range << ", x = " << worst.sin_at;
    EXPECT_LE(worst.cos_ulp, kMaxUlp) << "range " << range << ", x = " << worst.cos_at;
    EXPECT_GE(worst.exact_share(), kMinExactShare) << "range " << range;
  }
}

TEST(SinCos, WithinOneUlpNextToMultiplesOfHalfPiWhereTheReductionCancels) {
  // The doubles nearest k pi/2 and their neighbours: sin or cos is tiny there, so every bit of
  // pi/2 the reduction lacks would show as a large relative error.
  const long double half_pi = 1.570796326794896619231321691639751442L;
  Worst worst;
  for (int k = 1; k <= 63000; k += 7) {
    double x = static_cast<double>(k * half_pi);
    for (int step = 0; step < 3; ++step) x = std::nextafter(x, 0.0);
    for (int step = 0; step < 7; ++step, x = std::nextafter(x, 1e6)) worst.add(x), worst.add(-x);
  }
  std::printf("next to k pi/2: max error sin %.2f ulp (x = %.17g), cos %.2f ulp (x = %.17g)\n", worst.sin_ulp,
              worst.sin_at, worst.cos_ulp, worst.cos_at);
  EXPECT_LE(worst.sin_ulp, kMaxUlp) << "x = " << worst.sin_at;
  EXPECT_LE(worst.cos_ulp, kMaxUlp) << "x = " << worst.cos_at;
}

TEST(SinCos, EdgeCasesOfTheReduction) {
  const double quarter = 0.7853981633974483;  // the double nearest pi/4: the quadrant boundary
  const double cases[] = {0.0,
                          quarter,
                          std::nextafter(quarter, 0.0),
                          std::nextafter(quarter, 1.0),
                          3.0 * quarter,
                          1.5707963267948966,
                          3.141592653589793,
                          6.283185307179586,
                          1e-300,
                          std::numeric_limits<double>::denorm_min(),
                          kSinCosLimit,
                          std::nextafter(kSinCosLimit, 0.0),
                          12345.678};
  for (const double magnitude : cases)
    for (const double x : {magnitude, -magnitude}) {
      double s, c;
      sin_cos(x, s, c);
      EXPECT_LE(ulp_error(s, std::sin(x)), kMaxUlp) << "sin " << x << ": " << s << " vs " << std::sin(x);
      EXPECT_LE(ulp_error(c, std::cos(x)), kMaxUlp) << "cos " << x << ": " << c << " vs " << std::cos(x);
    }
  // Exact values and symmetries, as std:: has them: sin(±0) = ±0, cos 0 = 1, sin odd, cos even.
  double s, c;
  sin_cos(-0.0, s, c);
  EXPECT_TRUE(s == 0.0 && std::signbit(s));
  EXPECT_EQ(c, 1.0);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> angle(0.0, kSinCosLimit);
  for (int i = 0; i < 1000; ++i) {
    const double x = angle(rng);
    double s_pos, c_pos, s_neg, c_neg;
    sin_cos(x, s_pos, c_pos);
    sin_cos(-x, s_neg, c_neg);
    ASSERT_EQ(s_neg, -s_pos) << x;
    ASSERT_EQ(c_neg, c_pos) << x;
  }
}

TEST(SinCos, BeyondTheLimitAndForInfAndNaNTheStdFunctionsAnswer) {
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const double x : {std::nextafter(kSinCosLimit, inf), 1e6, -3e9, 1e300, inf, -inf, nan, -nan}) {
    EXPECT_FALSE(sin_cos_in_range(x)) << x;
    double s, c;
    sin_cos(x, s, c);
    if (std::isnan(std::sin(x))) {
      EXPECT_TRUE(std::isnan(s)) << x;
      EXPECT_TRUE(std::isnan(c)) << x;
    } else {
      EXPECT_EQ(s, std::sin(x)) << x;
      EXPECT_EQ(c, std::cos(x)) << x;
    }
  }
  for (const double x : {0.0, -0.0, 1.0, -kSinCosLimit, kSinCosLimit}) EXPECT_TRUE(sin_cos_in_range(x)) << x;
  // The flags ORed over a loop: one NaN among served angles marks the group.
  std::uint64_t flags = sin_cos_range_flag(1.0) | sin_cos_range_flag(-2.0);
  EXPECT_TRUE(sin_cos_in_range(flags));
  flags |= sin_cos_range_flag(nan);
  EXPECT_FALSE(sin_cos_in_range(flags));
}

TEST(SinCos, TheUnicycleGroupKernelGivesTheNumbersOfTheAgentByAgentForm) {
  // ranging_points over contiguous columns (vectorised, sin_cos_reduced) against ranging_point
  // per agent (scalar sin_cos), bit for bit, with and without headings beyond the limit.
  UnicycleBody model{.offset = 0.25};
  const int m = 37;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> uniform(-50.0, 50.0);
  for (const bool beyond : {false, true}) {
    Eigen::MatrixXd states(3, m), points(2, m), headings(2, m);
    for (int k = 0; k < m; ++k) states.col(k) << uniform(rng), uniform(rng), 100.0 * uniform(rng);
    if (beyond) states(2, 5) = 3e7;
    model.ranging_points(states, points, headings);
    for (int k = 0; k < m; ++k) {
      Eigen::Vector2d p;
      model.ranging_point(states.col(k), p);
      ASSERT_EQ(points(0, k), p[0]) << "agent " << k;
      ASSERT_EQ(points(1, k), p[1]) << "agent " << k;
      double s, c;
      sin_cos(states(2, k), s, c);
      ASSERT_EQ(headings(0, k), c) << "agent " << k;
      ASSERT_EQ(headings(1, k), s) << "agent " << k;
    }
    if (beyond) {
      EXPECT_EQ(headings(0, 5), std::cos(3e7));
    }
    // The derivatives kernel against the per-agent derivative.
    Eigen::MatrixXd commands(2, m);
    for (int k = 0; k < m; ++k) commands.col(k) << uniform(rng) / 20.0, uniform(rng) / 20.0;
    Eigen::MatrixXd group(3, m);
    model.max_speed = 0.4;
    model.max_turn_rate = 2.0;
    model.derivatives(states, commands, group, headings);
    for (int k = 0; k < m; ++k) {
      Eigen::Vector3d one;
      model.derivative(states.col(k), commands.col(k), one);
      ASSERT_EQ(group(0, k), one[0]) << "agent " << k;
      ASSERT_EQ(group(1, k), one[1]) << "agent " << k;
      ASSERT_EQ(group(2, k), one[2]) << "agent " << k;
    }
    model.max_speed = model.max_turn_rate = std::numeric_limits<double>::infinity();
  }
}

TEST(SinCos, TheUnicycleKernelGivesTheBitsOfTheScalarFormOverTheWholeRangeAndAnyGroupSize) {
  // The kernel runs the clone the processor selects (AVX-512, AVX2 or baseline vectors, and
  // their scalar remainders); sin_cos here is this file's baseline code. Group sizes around
  // the vector widths, headings up to the limit: every clone must give the baseline's bits
  // (no contraction into FMA, no reassociation).
  UnicycleBody model{.offset = 0.3};
  std::mt19937_64 rng(20261216);
  std::uniform_real_distribution<double> position(-50.0, 50.0), heading(-kSinCosLimit, kSinCosLimit);
  for (const int m : {1, 3, 4, 7, 8, 9, 15, 16, 17, 1003}) {
    Eigen::MatrixXd states(3, m), points(2, m), headings(2, m);
    for (int k = 0; k < m; ++k) {
      const double theta = k % 3 == 0 ? heading(rng) : (k % 3 == 1 ? position(rng) / 10.0 : position(rng));
      states.col(k) << position(rng), position(rng), theta;
    }
    model.ranging_points(states, points, headings);
    for (int k = 0; k < m; ++k) {
      double s, c;
      sin_cos(states(2, k), s, c);
      ASSERT_EQ(headings(0, k), c) << "m " << m << ", agent " << k << ", theta " << states(2, k);
      ASSERT_EQ(headings(1, k), s) << "m " << m << ", agent " << k << ", theta " << states(2, k);
      ASSERT_EQ(points(0, k), states(0, k) + model.offset * c) << "m " << m << ", agent " << k;
      ASSERT_EQ(points(1, k), states(1, k) + model.offset * s) << "m " << m << ", agent " << k;
    }
  }
}
