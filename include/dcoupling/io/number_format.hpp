#pragma once
/// Shortest round-trip decimal text for doubles: the same value always gives the same bytes.
#include <charconv>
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

}  // namespace dcoupling::io
