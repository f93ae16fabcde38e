#pragma once
/// Shortest round-trip decimal text for doubles: the same value always gives the same bytes.
#include <charconv>
#include <cstddef>
#include <cstdlib>
#include <string>

namespace dcoupling::io {

/// The longest shortest-round-trip text of a double: "-2.2250738585072014e-308".
inline constexpr std::size_t kMaxNumberChars = 24;

/// The shortest round-trip text of `value` at `out`, which has room for kMaxNumberChars;
/// returns the end. The same bytes as append_number, without a std::string per number.
inline char* write_number(char* out, double value) {
  return std::to_chars(out, out + kMaxNumberChars, value).ptr;
}

inline void append_number(std::string& out, double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, result.ptr);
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
