#pragma once
/// sin and cos of an angle without a library call, branch-free, so that a loop over many
/// angles (the unicycles' headings in a group step) compiles to vector code: Eigen 3.4
/// vectorises sin/cos for float only, and a std::sin/std::cos pair per agent was the
/// unicycle step's largest cost.
///
/// Method: |x| = k pi/2 + r with |r| <= pi/4 (k by rounding, pi/2 split in three parts whose
/// first two have 36 significant bits, so k P1 and k P2 are exact for k < 2^17, with the
/// rounding error of r carried as a tail), then minimax polynomials of sin r (to r^13) and
/// cos r (to r^14), fitted by scripts/fit_sin_cos_polynomials.py (relative errors below
/// 1.1e-17 on [-pi/4, pi/4]), and the quadrant k mod 4 by bit operations. sin is odd and
/// cos even exactly, as for std::. Within 1 ulp of glibc's std::sin/std::cos, and equal to
/// them in about 96% of cases, for |x| <= kSinCosLimit (tests/unit/test_sin_cos.cpp
/// measures both); beyond it, and for inf and NaN, the
/// std:: functions are used (sin_cos), so the result is never wrong, only slower.
#include <bit>
#include <cmath>
#include <cstdint>

namespace dcoupling {

/// The largest |x| (radians) the polynomial path serves: k = round(2|x|/pi) < 2^16.
inline constexpr double kSinCosLimit = 1e5;

namespace sin_cos_detail {
// pi/2 = kPio2Hi + kPio2Mid + kPio2Lo + O(5e-40); the first two have 36 significant bits.
inline constexpr double kPio2Hi = 0x1.921fb54440000p+0;
inline constexpr double kPio2Mid = 0x1.68c234c4c0000p-39;
inline constexpr double kPio2Lo = 0x1.98a2e03707345p-77;
inline constexpr double kTwoOverPi = 0x1.45f306dc9c883p-1;
// 1.5 * 2^52: adding it rounds a value below 2^51 to an integer, left in the low mantissa bits.
inline constexpr double kRoundShift = 0x1.8p52;
inline constexpr std::uint64_t kSignBit = std::uint64_t{1} << 63;
}  // namespace sin_cos_detail

/// sin x and cos x for |x| <= kSinCosLimit (any x gives finite, if wrong, numbers beyond
/// it and never traps: the callers pick std:: there). Inline, no branches, no calls.
inline void sin_cos_reduced(double x, double& sin_out, double& cos_out) noexcept {
  using namespace sin_cos_detail;
  const std::uint64_t x_bits = std::bit_cast<std::uint64_t>(x);
  const std::uint64_t sign = x_bits & kSignBit;
  const double a = std::bit_cast<double>(x_bits & ~kSignBit);  // |x|
  const double shifted = a * kTwoOverPi + kRoundShift;
  const double k = shifted - kRoundShift;
  const std::uint64_t quadrant = std::bit_cast<std::uint64_t>(shifted);  // low bits: k mod 4
  // r = a - k pi/2 with its rounding error in `tail`.
  const double t = a - k * kPio2Hi;  // exact (k kPio2Hi is exact and close to a)
  const double w = k * kPio2Mid;     // exact
  const double r = t - w;
  const double tail = ((t - r) - w) - k * kPio2Lo;
  const double z = r * r;
  // Minimax polynomials on |r| <= pi/4 (scripts/fit_sin_cos_polynomials.py; relative errors
  // 1.1e-17 and 1.1e-18 with these doubles): sin r = r + r^3 P(z), cos r = 1 - z/2 + z^2 Q(z),
  // P and Q of degree 5, each evaluated as (c0 + c1 z) + z^2 (c2 + c3 z) + z^4 (c4 + c5 z)
  // (Estrin): three short chains in parallel instead of one of five multiply-adds.
  const double z2 = z * z;
  const double z4 = z2 * z2;
  const double sin_poly = ((-0x1.5555555555548p-3 + z * 0x1.111111110f7d0p-7) +
                           z2 * (-0x1.a01a019bfdf03p-13 + z * 0x1.71de3567d4854p-19)) +
                          z4 * (-0x1.ae5e5a928e0bbp-26 + z * 0x1.5d8fd1fbef897p-33);
  const double cos_poly = ((0x1.555555555554bp-5 + z * -0x1.6c16c16c14f91p-10) +
                           z2 * (0x1.a01a019c844f5p-16 + z * -0x1.27e4f7eac4b95p-22)) +
                          z4 * (0x1.1ee9d7b4e1d2ep-29 + z * -0x1.8fa49a0742aa4p-37);
  // 1 - z/2 with its rounding error kept (the error term is exact: |z/2| < 1).
  const double half_z = 0.5 * z;
  const double one_minus = 1.0 - half_z;
  // sin(r + tail) = sin r + tail cos r, cos(r + tail) = cos r - tail sin r, to first order.
  const double s = r + ((r * z) * sin_poly + tail * one_minus);
  const double c = one_minus + (((1.0 - one_minus) - half_z) + (z2 * cos_poly - r * tail));
  // Quadrant: odd k swaps sin and cos; sin is negative for k mod 4 in {2, 3}, cos for {1, 2}.
  const std::uint64_t s_bits = std::bit_cast<std::uint64_t>(s), c_bits = std::bit_cast<std::uint64_t>(c);
  const std::uint64_t swapped = (s_bits ^ c_bits) & (std::uint64_t{0} - (quadrant & 1));
  const std::uint64_t sin_bits = s_bits ^ swapped, cos_bits = c_bits ^ swapped;
  sin_out = std::bit_cast<double>(sin_bits ^ ((quadrant & 2) << 62) ^ sign);
  cos_out = std::bit_cast<double>(cos_bits ^ (((quadrant + 1) & 2) << 62));
}

/// Has its top bit set exactly when sin_cos_reduced does not serve x (NaN, inf, |x| >
/// kSinCosLimit): the bits of |x| are then above the limit's. OR these over a loop and test
/// the result with sin_cos_in_range(flags): integer operations, so the loop still vectorises.
inline std::uint64_t sin_cos_range_flag(double x) noexcept {
  using namespace sin_cos_detail;
  return std::bit_cast<std::uint64_t>(kSinCosLimit) - (std::bit_cast<std::uint64_t>(x) & ~kSignBit);
}
/// True when the flags (one, or several ORed) say every x is served by sin_cos_reduced.
inline bool sin_cos_in_range(std::uint64_t flags) noexcept { return (flags >> 63) == 0; }
/// True when sin_cos_reduced serves x (false for NaN, inf and |x| > kSinCosLimit).
inline bool sin_cos_in_range(double x) noexcept { return sin_cos_in_range(sin_cos_range_flag(x)); }

/// sin x and cos x for any x: the polynomial within kSinCosLimit, std:: beyond.
inline void sin_cos(double x, double& sin_out, double& cos_out) noexcept {
  if (sin_cos_in_range(x)) return sin_cos_reduced(x, sin_out, cos_out);
  sin_out = std::sin(x);
  cos_out = std::cos(x);
}

}  // namespace dcoupling
