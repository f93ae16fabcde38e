#pragma once
/// Shortest round-trip decimal text for doubles: the same value always gives the same bytes.
#include <array>
#include <bit>
#include <charconv>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>

namespace dcoupling::io {

/// The longest shortest-round-trip text of a double: "-2.2250738585072014e-308".
inline constexpr std::size_t kMaxNumberChars = 24;

namespace detail {

// The shortest decimal in a double's rounding interval, found with exact integer arithmetic for
// v = c 2^q with c in [2^52, 2^53) and q in [-89, -1] (|v| in [2^-37, 2^52): every coordinate,
// time and W of a trajectory); std::to_chars does the rest. Let u = 10^k with k the largest
// such that u <= the interval's width (2^q, or 3/4 2^q below a power of two). The interval R
// holds a multiple of u and at most one multiple of 10 u. If it holds one, the nearest
// multiples of 10 u below and above v are the only candidates and the one in R is the
// shortest (its trailing zeros dropped); otherwise all multiples of u in R have as many
// digits, and the nearer of s u <= v < (s + 1) u wins, an exact tie going to even s. The ends
// of R are in it when c is even (strtod rounds half to even). All values are scaled by 4/u:
// X = cb 5^K 2^(q + K) with K = -k <= 27, cb = 4c - 2 (or - 1), 4c, 4c + 2, exact in 128 bits.
inline constexpr int kMinFastExponent = -89;

__extension__ typedef unsigned __int128 Uint128;  // GCC and Clang; __extension__: no -Wpedantic

struct Scaled {
  std::uint64_t floor;  ///< floor(X)
  bool exact;           ///< X is an integer
};

inline constexpr std::array<std::uint64_t, 28> kPowersOf5 = [] {
  std::array<std::uint64_t, 28> t{};
  std::uint64_t x = 1;
  for (auto& v : t) v = x, x *= 5;
  return t;
}();

// K(|q|) = -k: the least K with 10^K >= 2^|q| (width 2^q), or with 3 10^K >= 4 2^|q| (3/4 2^q).
template <int Numerator, int Denominator>
inline constexpr std::array<std::int8_t, 1 - kMinFastExponent> kDecimalShifts = [] {
  std::array<std::int8_t, 1 - kMinFastExponent> t{};
  for (int e = 0; e <= -kMinFastExponent; ++e) {
    const Uint128 width = (static_cast<Uint128>(1) << e) * Numerator;
    Uint128 power = Denominator;
    int K = 0;
    while (power < width) power *= 10, ++K;
    t[static_cast<std::size_t>(e)] = static_cast<std::int8_t>(K);
  }
  return t;
}();
static_assert(kDecimalShifts<1, 1>[-kMinFastExponent] <= 27 && kDecimalShifts<4, 3>[-kMinFastExponent] <= 27,
              "5^K must fit in 64 bits");

// floor(cb 5^K / 2^shift) and whether it is exact, for shift in [0, 62] (X < 2^59).
inline Scaled scaled(std::uint64_t cb, std::uint64_t power_of_5, int shift) {
  const Uint128 x = static_cast<Uint128>(cb) * power_of_5;
  const auto high = static_cast<std::uint64_t>(x >> 64), low = static_cast<std::uint64_t>(x);
  if (shift == 0) return {low, true};
  return {(low >> shift) | (high << (64 - shift)), (low << (64 - shift)) == 0};
}

inline constexpr char kDigitPairs[201] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";

// x < 10^8 as 8 digits at out[0, 8): four independent pairs, not a chain of divisions.
inline void write_8_digits(char* out, std::uint32_t x) {
  const std::uint32_t high = x / 10000, low = x % 10000;
  std::memcpy(out, kDigitPairs + 2 * (high / 100), 2);
  std::memcpy(out + 2, kDigitPairs + 2 * (high % 100), 2);
  std::memcpy(out + 4, kDigitPairs + 2 * (low / 100), 2);
  std::memcpy(out + 6, kDigitPairs + 2 * (low % 100), 2);
}

// m < 10^17 as 17 digits, leading zeros included, at out[0, 17).
inline void write_17_digits(char* out, std::uint64_t m) {
  const std::uint64_t high = m / 100000000;  // < 10^9
  const auto low = static_cast<std::uint32_t>(m - high * 100000000);
  const auto top = static_cast<std::uint32_t>(high / 100000000);
  out[0] = static_cast<char>('0' + top);
  write_8_digits(out + 1, static_cast<std::uint32_t>(high - std::uint64_t{top} * 100000000));
  write_8_digits(out + 9, low);
}

inline constexpr std::array<std::uint64_t, 20> kPowersOf10 = [] {
  std::array<std::uint64_t, 20> t{};
  std::uint64_t x = 1;
  for (auto& v : t) v = x, x *= 10;
  return t;
}();

// The number of decimal digits of m >= 1: t = floor(log10 2^bits) is that or one less.
inline int digit_count(std::uint64_t m) {
  const int t = (static_cast<int>(std::bit_width(m)) * 1233) >> 12;
  return t + (m >= kPowersOf10[static_cast<std::size_t>(t)] ? 1 : 0);
}

// m 10^k (1 <= m < 10^17) as std::to_chars(value) writes it: %f or %e, whichever is shorter,
// %f on a tie. Fixed-size copies of 17 digits: out has room for kMaxNumberChars.
inline char* write_decimal(char* out, std::uint64_t m, int k) {
  const int n = digit_count(m);
  char buffer[40];
  write_17_digits(buffer, m);
  std::memset(buffer + 17, '0', sizeof buffer - 17);  // what the fixed-size copies read past the digits
  const char* digits = buffer + 17 - n;
  const int e = k + n - 1;  // m 10^k = d.ddd 10^e
  const int abs_e = e < 0 ? -e : e;
  const int scientific = n + (n > 1) + 2 + (abs_e >= 100 ? 3 : 2);
  const int fixed = e >= 0 ? (n <= e + 1 ? e + 1 : n + 1) : n + 1 - e;
  if (fixed <= scientific) {
    if (e < 0) {  // 0.000ddd, at most 3 zeros (else %e is shorter)
      std::memcpy(out, "0.000", 5);
      std::memcpy(out + 1 - e, digits, 17);
    } else if (n <= e + 1) {  // ddd000
      std::memcpy(out, digits, 17);
      std::memset(out + n, '0', static_cast<std::size_t>(e + 1 - n));
    } else {  // dd.ddd
      std::memcpy(out, digits, 16);
      out[e + 1] = '.';
      if (e <= 5)  // the fraction in one fixed-size copy within kMaxNumberChars (a sign included)
        std::memcpy(out + e + 2, digits + e + 1, 16);
      else
        std::memcpy(out + e + 2, digits + e + 1, static_cast<std::size_t>(n - e - 1));
    }
    return out + fixed;
  }
  out[0] = digits[0];  // d.ddde-XX
  out[1] = '.';
  std::memcpy(out + 2, digits + 1, 16);
  char* p = out + (n > 1 ? n + 1 : 1);
  *p++ = 'e';
  *p++ = e < 0 ? '-' : '+';
  if (abs_e >= 100) *p++ = static_cast<char>('0' + abs_e / 100);
  std::memcpy(p, kDigitPairs + (abs_e % 100) * 2, 2);
  return p + 2;
}

}  // namespace detail

/// The shortest round-trip text of `value` at `out`, which has room for kMaxNumberChars;
/// returns the end (the bytes after it, up to out + kMaxNumberChars, may have been written).
/// The same bytes as std::to_chars(out, end, value), in about half its time for the values
/// the exact path covers (detail above).
inline char* write_number(char* out, double value) {
  using namespace detail;
  const auto bits = std::bit_cast<std::uint64_t>(value);
  const int biased = static_cast<int>(bits >> 52) & 0x7ff;
  const int q = biased - 1075;
  if (biased == 0 || q < kMinFastExponent || q >= 0)
    return std::to_chars(out, out + kMaxNumberChars, value).ptr;
  if (bits >> 63) *out++ = '-';
  const std::uint64_t c = (bits & ((std::uint64_t{1} << 52) - 1)) | (std::uint64_t{1} << 52);
  const bool below_power_of_two = c == std::uint64_t{1} << 52 && biased > 1;  // the lower gap is half
  const int K = below_power_of_two ? kDecimalShifts<4, 3>[static_cast<std::size_t>(-q)]
                                   : kDecimalShifts<1, 1>[static_cast<std::size_t>(-q)];
  const int shift = -q - K;
  const std::uint64_t power = kPowersOf5[static_cast<std::size_t>(K)];
  const std::uint64_t cb = c << 2;
  const Scaled lower = scaled(cb - (below_power_of_two ? 1 : 2), power, shift);
  const Scaled middle = scaled(cb, power, shift);
  const Scaled upper = scaled(cb + 2, power, shift);
  const bool ends_in = (c & 1) == 0;
  const auto in_interval = [&](std::uint64_t m) {  // m u in R, compared as 4 m against the X
    const std::uint64_t x = m << 2;
    const bool above = lower.floor < x || (ends_in && lower.floor == x && lower.exact);
    const bool below = x < upper.floor || (x == upper.floor && (ends_in || !upper.exact));
    return above && below;
  };
  const std::uint64_t s = middle.floor >> 2;
  std::uint64_t m;
  int k = -K;
  const std::uint64_t s10 = s / 10 * 10;
  if (const bool down = in_interval(s10), up = in_interval(s10 + 10); down != up) {
    m = (down ? s10 : s10 + 10) / 10, ++k;
    while (m % 10 == 0) m /= 10, ++k;
  } else {  // s u if only it is in R, (s + 1) u if only it is, else the nearer: 4 v / u against 4 s + 2
    const std::uint64_t half = (s << 2) + 2;
    const bool nearer_down = middle.floor < half || (middle.floor == half && middle.exact && (s & 1) == 0);
    const bool down1 = in_interval(s), up1 = in_interval(s + 1);
    m = s + static_cast<std::uint64_t>(!down1 || (up1 && !nearer_down));
  }
  return write_decimal(out, m, k);
}

inline void append_number(std::string& out, double value) {
  char buffer[kMaxNumberChars];
  out.append(buffer, write_number(buffer, value));
}

inline std::string format_number(double value) {
  std::string s;
  append_number(s, value);
  return s;
}

/// A sample time t = k dt as the decimal a reader expects: rounded to 15 significant
/// digits (7 x 0.05 is written 0.35, not 0.35000000000000003). The rounding moves t by
/// less than 1e-15 t, so `t / dt` still gives k.
inline double rounded_time(double t) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, t, std::chars_format::general, 15);
  *result.ptr = '\0';
  return std::strtod(buffer, nullptr);
}

inline void append_time(std::string& out, double t) { append_number(out, rounded_time(t)); }

}  // namespace dcoupling::io
