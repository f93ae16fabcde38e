#include "dcoupling/control/agent_model.hpp"

#include "dcoupling/core/invalid_input.hpp"

namespace dcoupling {

namespace agent_model_detail {

// GCC and clang emit each version and an ifunc resolver (x86-64 only; elsewhere one version).
// avx512f brings FMA: this file is compiled with -ffp-contract=off (src/CMakeLists.txt) so every
// clone gives the same bits; clang (whose inline headers already contract a * b + c) gets avx2
// and the baseline.
#if defined(__x86_64__) && !defined(__APPLE__) && !defined(__clang__)
#define DCOUPLING_AVX2_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#elif defined(__x86_64__) && !defined(__APPLE__)
#define DCOUPLING_AVX2_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define DCOUPLING_AVX2_CLONES
#endif

DCOUPLING_AVX2_CLONES
bool unicycle_points_kernel(double offset, const double* states, double* points, double* headings,
                            Eigen::Index m) noexcept {
  std::uint64_t range_flags = 0;
  for (Eigen::Index k = 0; k < m; ++k) {
    const double theta = states[3 * k + 2];
    range_flags |= sin_cos_range_flag(theta);
    double s, c;
    sin_cos_reduced(theta, s, c);
    headings[2 * k] = c;
    headings[2 * k + 1] = s;
    points[2 * k] = states[3 * k] + offset * c;
    points[2 * k + 1] = states[3 * k + 1] + offset * s;
  }
  return sin_cos_in_range(range_flags);
}

DCOUPLING_AVX2_CLONES
void unicycle_derivatives_kernel(const UnicycleBody& body, const double* headings, const double* commands,
                                 double* derivatives, Eigen::Index m) noexcept {
  const double inverse_offset = 1.0 / body.offset, max_speed = body.max_speed,
               max_turn_rate = body.max_turn_rate;
  for (Eigen::Index k = 0; k < m; ++k)
    UnicycleBody::rates(headings[2 * k], headings[2 * k + 1], commands[2 * k], commands[2 * k + 1],
                        inverse_offset, max_speed, max_turn_rate, derivatives[3 * k], derivatives[3 * k + 1],
                        derivatives[3 * k + 2]);
}

#undef DCOUPLING_AVX2_CLONES

}  // namespace agent_model_detail

namespace {
template <class... B>
std::vector<std::string_view> names_of(std::variant<B...>*) {
  return {B::name...};
}
}  // namespace

std::vector<std::string_view> body_names() { return names_of(static_cast<AgentBodyVariant*>(nullptr)); }

}  // namespace dcoupling
