#pragma once
/// Shortest round-trip decimal text for doubles: the same value always gives the same bytes.
#include <charconv>
#include <cstdlib>
#include <string>

namespace dcoupling::io {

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
