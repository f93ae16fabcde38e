#pragma once
/// Text for the `expected ..., got ...` messages: a matrix's "rows x cols", a number's shortest
/// round-trip form.
#include <Eigen/Core>
#include <charconv>
#include <string>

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

}  // namespace dcoupling
