#pragma once
/// Size contracts of the allocation-free (noexcept) entry points.
///
///   DCOUPLING_CHECK_ARGUMENT_SIZE(actual, expected)
///   DCOUPLING_CHECK_ARGUMENT_SHAPE(matrix, rows, cols)   (both of matrix.rows(), .cols())
///
/// placed as the first lines of such a function: when the check is active and
/// actual != expected, prints what was wrong and where, then aborts (a noexcept hot path
/// cannot throw, and writing past a buffer is worse). Active in Debug and sanitizer builds
/// (no NDEBUG); compiled out otherwise, so the release hot path pays nothing. Force it either
/// way with -DDCOUPLING_ARGUMENT_CHECKS=1 or =0 (for the whole build: the templates in the
/// headers must agree across translation units). Throwing entry points keep their
/// std::invalid_argument checks; these are for the ones that cannot throw.
#include <cstdio>
#include <cstdlib>

#ifndef DCOUPLING_ARGUMENT_CHECKS
#ifdef NDEBUG
#define DCOUPLING_ARGUMENT_CHECKS 0
#else
#define DCOUPLING_ARGUMENT_CHECKS 1
#endif
#endif

namespace dcoupling::detail {

inline constexpr bool argument_checks_enabled = DCOUPLING_ARGUMENT_CHECKS != 0;

[[noreturn]] inline void argument_size_failure(const char* actual_expression, long long actual,
                                               const char* expected_expression, long long expected,
                                               const char* function, const char* file, int line) noexcept {
  std::fprintf(stderr, "%s:%d: %s: argument size check failed: %s is %lld, expected %s = %lld\n", file, line,
               function, actual_expression, actual, expected_expression, expected);
  std::abort();
}

}  // namespace dcoupling::detail

#if DCOUPLING_ARGUMENT_CHECKS
#define DCOUPLING_CHECK_ARGUMENT_SIZE(actual, expected)                                                      \
  do {                                                                                                       \
    const long long dcoupling_actual_ = static_cast<long long>(actual);                                      \
    const long long dcoupling_expected_ = static_cast<long long>(expected);                                  \
    if (dcoupling_actual_ != dcoupling_expected_)                                                            \
      ::dcoupling::detail::argument_size_failure(#actual, dcoupling_actual_, #expected, dcoupling_expected_, \
                                                 __func__, __FILE__, __LINE__);                              \
  } while (false)
#else
#define DCOUPLING_CHECK_ARGUMENT_SIZE(actual, expected) \
  do {                                                  \
  } while (false)
#endif

#define DCOUPLING_CHECK_ARGUMENT_SHAPE(matrix, expected_rows, expected_cols) \
  do {                                                                       \
    DCOUPLING_CHECK_ARGUMENT_SIZE((matrix).rows(), expected_rows);           \
    DCOUPLING_CHECK_ARGUMENT_SIZE((matrix).cols(), expected_cols);           \
  } while (false)
