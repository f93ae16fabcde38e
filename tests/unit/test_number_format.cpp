// write_number against libstdc++'s std::to_chars (Ryu), an independent shortest round-trip
// implementation: the same bytes for every kind of double the fast path sees and the ones it hands on.
#include <gtest/gtest.h>

#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>

#include "dcoupling/io/number_format.hpp"

using dcoupling::io::kMaxNumberChars;
using dcoupling::io::write_number;

namespace {

// "" when write_number(v) is std::to_chars(v) and writes nothing past out + kMaxNumberChars, else what
// differs.
std::string mismatch(double v) {
  char expected[64];
  const char* expected_end = std::to_chars(expected, expected + sizeof expected, v).ptr;
  char got[64];
  std::memset(got, '#', sizeof got);
  const char* end = write_number(got, v);
  const std::string want(static_cast<const char*>(expected), expected_end),
      have(static_cast<const char*>(got), end);
  for (std::size_t i = kMaxNumberChars; i < sizeof got; ++i)
    if (got[i] != '#') return have + ": wrote past kMaxNumberChars";
  return have == want ? "" : "got " + have + ", std::to_chars gives " + want;
}

}  // namespace

TEST(NumberFormat, WriteNumberIsStdToCharsForRandomBitsAroundTheFastRange) {
  std::mt19937_64 rng(33);
  for (int i = 0; i < 60000; ++i) {
    // Biased exponents 2^-70 .. 2^70: inside [2^-37, 2^52) the exact path, outside std::to_chars.
    const std::uint64_t exponent = 1023 - 70 + rng() % 141;
    const std::uint64_t bits = (rng() & ~(std::uint64_t{0xfff} << 52)) | (exponent << 52) | (rng() & 1) << 63;
    const double v = std::bit_cast<double>(bits);
    ASSERT_EQ(mismatch(v), "") << std::hexfloat << v;
    ASSERT_EQ(mismatch(std::nextafter(v, 0.0)), "") << std::hexfloat << v;
  }
}

TEST(NumberFormat, WriteNumberIsStdToCharsForShortDecimalsAndTheirNeighbours) {
  // j / 10^d: the shorter candidates (a multiple of 10 u in the interval), trailing zeros, ties.
  std::mt19937_64 rng(34);
  for (int i = 0; i < 40000; ++i) {
    const auto j = static_cast<std::int64_t>(rng() % 2000001) - 1000000;
    const int d = static_cast<int>(rng() % 20);
    const double v = std::strtod((std::to_string(j) + "e-" + std::to_string(d)).c_str(), nullptr);
    ASSERT_EQ(mismatch(v), "") << j << "e-" << d;
    ASSERT_EQ(mismatch(std::nextafter(v, 1e300)), "") << j << "e-" << d << " + 1 ulp";
    ASSERT_EQ(mismatch(std::nextafter(v, -1e300)), "") << j << "e-" << d << " - 1 ulp";
  }
  for (std::int64_t j = 0; j < 20000; ++j) {
    ASSERT_EQ(mismatch(static_cast<double>(j)), "") << j;
    ASSERT_EQ(mismatch(static_cast<double>(j) / 8), "") << j << " / 8";
    ASSERT_EQ(mismatch(static_cast<double>(j) * 1e10), "") << j << " e10";
  }
}

TEST(NumberFormat, WriteNumberIsStdToCharsAtPowersOfTwoAndSpecialValues) {
  // Below a power of two the lower gap is half the upper one (the 3/4 2^q interval).
  for (int e = -1074; e <= 1023; ++e) {
    const double v = std::ldexp(1.0, e);
    for (double w : {v, -v, std::nextafter(v, 0.0), std::nextafter(v, 2 * v), 3 * v, 5 * v})
      ASSERT_EQ(mismatch(w), "") << "2^" << e << ": " << std::hexfloat << w;
  }
  for (double v : {0.0, -0.0, 1e-5, 1e-4, 1e-3, 0.1, 0.2, 0.35, 0.1 + 0.2, 1e15, 1e16, 4503599627370496.0,
                   5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, HUGE_VAL, -HUGE_VAL,
                   std::numeric_limits<double>::quiet_NaN()})
    EXPECT_EQ(mismatch(v), "") << v;
  char text[kMaxNumberChars];  // the layouts, spelled out
  EXPECT_EQ(std::string(text, write_number(text, 0.35)), "0.35");
  EXPECT_EQ(std::string(text, write_number(text, 1e-4)), "1e-04");
  EXPECT_EQ(std::string(text, write_number(text, 0.001)), "0.001");
  EXPECT_EQ(std::string(text, write_number(text, -12.5)), "-12.5");
  EXPECT_EQ(std::string(text, write_number(text, 1e15)), "1e+15");
  EXPECT_EQ(std::string(text, write_number(text, 0.1 + 0.2)), "0.30000000000000004");
}
