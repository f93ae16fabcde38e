#pragma once
// Number checks for options, in the words of the scenario messages ("expected a number > 0,
// got 0"). CLI11's own ranges print their bounds with "%f" (DBL_MAX as 309 digits, the
// smallest positive double as 0.000000) and cannot say whether an end is included.
#include <CLI/CLI.hpp>
#include <charconv>
#include <cstdint>
#include <limits>
#include <string>

#include "dcoupling/io/number_format.hpp"

namespace dcoupling::cli {

namespace detail {

// The whole text as a double (NaN and infinities included, so the checks below refuse them).
inline bool whole_number_text(const std::string& text, double& value) {
  const char* begin = text.data() + (!text.empty() && text[0] == '+' ? 1 : 0);
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  return begin != end && ptr == end && (ec == std::errc() || ec == std::errc::result_out_of_range);
}

inline CLI::Validator number_check(std::string description, double lower, bool lower_inclusive, double upper,
                                   bool upper_inclusive) {
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        double v = 0.0;
        const bool parsed = whole_number_text(text, v);
        // Negated comparisons: NaN fails every one of them.
        const bool ok = parsed && !(lower_inclusive ? !(v >= lower) : !(v > lower)) &&
                        !(upper_inclusive ? !(v <= upper) : !(v < upper)) && v - v == 0.0;
        return ok ? std::string() : "expected " + description + ", got " + text;
      },
      description);
}

}  // namespace detail

/// x > 0, finite.
inline CLI::Validator positive_number() {
  return detail::number_check("a number > 0", 0.0, false, std::numeric_limits<double>::infinity(), false);
}
/// x >= 0, finite.
inline CLI::Validator nonnegative_number() {
  return detail::number_check("a number >= 0", 0.0, true, std::numeric_limits<double>::infinity(), false);
}
/// lower <= x <= upper.
inline CLI::Validator number_in(double lower, double upper) {
  return detail::number_check(
      "a number in [" + io::format_number(lower) + ", " + io::format_number(upper) + "]", lower, true, upper,
      true);
}
/// A whole number lower <= k <= upper (written without a fraction or exponent).
inline CLI::Validator whole_number_in(std::int64_t lower, std::int64_t upper) {
  const std::string description =
      "a whole number from " + std::to_string(lower) + " to " + std::to_string(upper);
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        std::int64_t k = 0;
        const char* begin = text.data() + (!text.empty() && text[0] == '+' ? 1 : 0);
        const char* end = text.data() + text.size();
        const auto [ptr, ec] = std::from_chars(begin, end, k);
        const bool ok = begin != end && ptr == end && ec == std::errc() && k >= lower && k <= upper;
        return ok ? std::string() : "expected " + description + ", got " + text;
      },
      description);
}

}  // namespace dcoupling::cli
