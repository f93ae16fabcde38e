#include "dcoupling/sim/measurement.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "dcoupling/core/invalid_input.hpp"

namespace dcoupling {

// The widest square root the CPU has, chosen once at run time (x86-64; elsewhere Eigen's).
// sqrt is correctly rounded in every instruction set, so every width gives the same bits.
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
namespace {
__attribute__((target("avx512f"))) void sqrt_avx512(double* values, Eigen::Index count) noexcept {
  Eigen::Index i = 0;
  for (; i + 8 <= count; i += 8) {
    const __m512d x = _mm512_loadu_pd(values + i);
    // The masked form with every lane set: GCC 12's _mm512_sqrt_pd warns of its undefined source.
    _mm512_storeu_pd(values + i, _mm512_mask_sqrt_pd(x, 0xFF, x));
  }
  for (; i < count; ++i) values[i] = _mm_cvtsd_f64(_mm_sqrt_pd(_mm_set_sd(values[i])));
}
__attribute__((target("avx"))) void sqrt_avx(double* values, Eigen::Index count) noexcept {
  Eigen::Index i = 0;
  for (; i + 4 <= count; i += 4) _mm256_storeu_pd(values + i, _mm256_sqrt_pd(_mm256_loadu_pd(values + i)));
  for (; i < count; ++i) values[i] = _mm_cvtsd_f64(_mm_sqrt_pd(_mm_set_sd(values[i])));
}
void sqrt_sse2(double* values, Eigen::Index count) noexcept {
  Eigen::Map<Eigen::ArrayXd> v(values, count);
  v = v.sqrt();
}
// The uniform noise of one block of ranges: the generator's outputs first (the loop then
// holds nothing but xoshiro's own dependency chain), then the conversions and additions 8
// at a time. Each lane computes what Rng::uniform does, in the same order and roundings
// (this file is compiled with -ffp-contract=off: no fused multiply-add), so the bits are the
// scalar loop's.
__attribute__((target("avx512f,avx512dq"))) void add_uniform_noise_avx512(Rng& rng, double lo, double hi,
                                                                          double* d, Eigen::Index count) noexcept {
  constexpr Eigen::Index kBlock = 64;
  alignas(64) std::uint64_t raw[kBlock];
  const __m512d low = _mm512_set1_pd(lo), width = _mm512_set1_pd(hi - lo), scale = _mm512_set1_pd(0x1.0p-53);
  for (Eigen::Index start = 0; start < count; start += kBlock) {
    const Eigen::Index n = std::min(kBlock, count - start);
    for (Eigen::Index k = 0; k < n; ++k) raw[k] = rng.next();
    double* block = d + start;
    Eigen::Index k = 0;
    for (; k + 8 <= n; k += 8) {
      const __m512i x = _mm512_load_si512(raw + k);
      const __m512i bits = _mm512_mask_srli_epi64(x, 0xFF, x, 11);  // masked: see sqrt_avx512
      const __m512d u = _mm512_mul_pd(_mm512_cvtepu64_pd(bits), scale);  // exact: 53 bits times 2^-53
      const __m512d noise = _mm512_add_pd(low, _mm512_mul_pd(width, u));
      _mm512_storeu_pd(block + k, _mm512_add_pd(_mm512_loadu_pd(block + k), noise));
    }
    for (; k < n; ++k) block[k] += lo + (hi - lo) * (static_cast<double>(raw[k] >> 11) * 0x1.0p-53);
  }
}

// xoshiro256** (core/random.hpp) in 8 lanes, each lane one generator: the same operations
// on 64-bit integers (x * 5 as x + 4x, x * 9 as x + 8x: equal mod 2^64), then Rng::uniform's
// conversion and roundings. GCC's and clang's vector types keep this to plain operators.
__attribute__((target("avx512f,avx512dq"))) void draw_uniform_lanes_avx512(Rng* rngs, double lo, double hi,
                                                                           double* draws,
                                                                           Eigen::Index count) noexcept {
  using Words = std::uint64_t __attribute__((vector_size(64)));
  using Doubles = double __attribute__((vector_size(64)));
  Words s0, s1, s2, s3;
  Doubles low, width, scale;
  for (int r = 0; r < 8; ++r) {
    const std::uint64_t(&w)[4] = rngs[r].words();
    s0[r] = w[0], s1[r] = w[1], s2[r] = w[2], s3[r] = w[3];
    low[r] = lo, width[r] = hi - lo, scale[r] = 0x1.0p-53;
  }
  for (Eigen::Index i = 0; i < count; ++i) {
    const Words five = s1 + (s1 << 2);
    const Words turned = (five << 7) | (five >> 57);
    const Words result = turned + (turned << 3);
    const Words t = s1 << 17;
    s2 ^= s0;
    s3 ^= s1;
    s1 ^= s2;
    s0 ^= s3;
    s2 ^= t;
    s3 = (s3 << 45) | (s3 >> 19);
    const Doubles u = __builtin_convertvector(result >> 11, Doubles) * scale;  // exact: 53 bits times 2^-53
    const Doubles value = low + width * u;
    std::memcpy(draws + 8 * i, &value, sizeof value);
  }
  for (int r = 0; r < 8; ++r) {
    std::uint64_t(&w)[4] = rngs[r].words();
    w[0] = s0[r], w[1] = s1[r], w[2] = s2[r], w[3] = s3[r];
  }
}

bool cpu_has_avx512_dq() noexcept {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq");
}

using SqrtKernel = void (*)(double*, Eigen::Index) noexcept;
SqrtKernel pick_sqrt_kernel() noexcept {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f")) return sqrt_avx512;
  if (__builtin_cpu_supports("avx")) return sqrt_avx;
  return sqrt_sse2;
}
}  // namespace

void sqrt_in_place(double* values, Eigen::Index count) noexcept {
  static const SqrtKernel kernel = pick_sqrt_kernel();  // a function's static: set before any use
  kernel(values, count);
}

bool uniform_noise_lanes_available() noexcept {
  static const bool wide = cpu_has_avx512_dq();
  return wide;
}

void draw_uniform_noise_lanes(Rng* rngs, double lo, double hi, double* draws, Eigen::Index count) noexcept {
  draw_uniform_lanes_avx512(rngs, lo, hi, draws, count);
}

void add_uniform_noise(Rng& rng, double lo, double hi, double* d, Eigen::Index count) noexcept {
  if (uniform_noise_lanes_available()) {
    add_uniform_noise_avx512(rng, lo, hi, d, count);
    return;
  }
  for (Eigen::Index j = 0; j < count; ++j) d[j] += rng.uniform(lo, hi);
}
#else
void sqrt_in_place(double* values, Eigen::Index count) noexcept {
  Eigen::Map<Eigen::ArrayXd> v(values, count);
  v = v.sqrt();
}
void add_uniform_noise(Rng& rng, double lo, double hi, double* d, Eigen::Index count) noexcept {
  for (Eigen::Index j = 0; j < count; ++j) d[j] += rng.uniform(lo, hi);
}
bool uniform_noise_lanes_available() noexcept { return false; }
void draw_uniform_noise_lanes(Rng* rngs, double lo, double hi, double* draws, Eigen::Index count) noexcept {
  for (Eigen::Index i = 0; i < count; ++i)
    for (int r = 0; r < 8; ++r) draws[8 * i + r] = rngs[r].uniform(lo, hi);
}
#endif

void NoiseModel::validate() const {
  if (!std::isfinite(magnitude) || magnitude < 0.0)
    throw InvalidInput("noise", "a finite noise magnitude >= 0", value_text(magnitude));
  if (!(dropout >= 0.0 && dropout < 1.0))
    throw InvalidInput("noise", "a dropout probability in [0, 1)", value_text(dropout));
  if (!(outlier_probability >= 0.0 && outlier_probability <= 1.0))
    throw InvalidInput("noise", "an outlier probability in [0, 1]", value_text(outlier_probability));
  if (!(std::isfinite(outlier_low) && std::isfinite(outlier_high) && 0.0 <= outlier_low &&
        outlier_low <= outlier_high))
    throw InvalidInput("noise", "outlier magnitudes 0 <= lo <= hi",
                       "[" + value_text(outlier_low) + ", " + value_text(outlier_high) + "]");
}

std::string NoiseModel::prediction_scope() const {
  if (!has_range_faults()) return "";
  return "noise-free loop: the prediction assumes every range arrives and none is an NLOS outlier; with "
         "dropouts and outliers it is local (a guide, not a guarantee)";
}

std::string NoiseModel::name() const {
  switch (kind) {
    case Kind::none: return "none";
    case Kind::uniform: return "uniform";
    case Kind::gaussian: return "gaussian";
  }
  return "?";
}

}  // namespace dcoupling
