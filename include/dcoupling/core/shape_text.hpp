#pragma once
/// Text for the `expected ..., got ...` messages: a matrix's "rows x cols", a number's shortest
/// round-trip form.
#include <Eigen/Core>
#include <charconv>
#include <string>
#include <type_traits>

namespace dcoupling {

inline std::string shape_text(const Eigen::MatrixXd& m) {
  return std::to_string(m.rows()) + "x" + std::to_string(m.cols());
}

/// The shortest text that reads back as v (1e+300, not %.17g's 1.0000000000000001e+300; two
/// values 1e-12 apart never print alike).
inline std::string number_text(double v) {
  char text[32];
  const auto end = std::to_chars(text, text + sizeof text, v).ptr;
  return std::string(text, end);
}

/// A value in a message: an integer as std::to_string writes it, a floating-point number by
/// number_text (std::to_string's fixed six decimals print 1e-9 as 0.000000).
template <class T>
std::string value_text(T v) {
  if constexpr (std::is_floating_point_v<T>)
    return number_text(static_cast<double>(v));
  else
    return std::to_string(v);
}

}  // namespace dcoupling
