#pragma once
/// Seeded, platform-independent random numbers.
///
/// std::uniform_real_distribution and std::normal_distribution are implementation-defined,
/// so the same seed could give different bytes with another standard library. Everything
/// random in dcoupling draws from this generator instead: xoshiro256** seeded through
/// SplitMix64 from a base seed and any number of stream indices (trial, angle, agent...).
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <numbers>

namespace dcoupling {

/// SplitMix64 step: a bijective 64-bit mixer, used to derive independent seeds.
constexpr std::uint64_t splitmix64(std::uint64_t& state) noexcept {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

/// A seed that depends only on `seed` and the ordered `streams` (for handing to a
/// function that derives its own streams, e.g. one simulation inside a sweep).
inline std::uint64_t derive_seed(std::uint64_t seed, std::initializer_list<std::uint64_t> streams) noexcept {
  std::uint64_t mix = seed ^ 0xD1B54A32D192ED03ULL;
  for (std::uint64_t s : streams) {
    std::uint64_t t = mix ^ (s * 0x9E3779B97F4A7C15ULL + 0x2545F4914F6CDD1DULL);
    mix = splitmix64(t);
  }
  return mix;
}

class Rng {
 public:
  /// A generator whose stream depends only on `seed` and the ordered `streams` indices.
  explicit Rng(std::uint64_t seed, std::initializer_list<std::uint64_t> streams = {}) noexcept {
    std::uint64_t mix = seed;
    for (std::uint64_t s : streams) {
      std::uint64_t t = mix ^ (s + 0x632BE59BD9B4E019ULL);
      mix = splitmix64(t);
    }
    for (auto& word : state_) word = splitmix64(mix);
  }

  std::uint64_t next() noexcept {
    const std::uint64_t result = rotl(state_[1] * 5, 7) * 9;
    const std::uint64_t t = state_[1] << 17;
    state_[2] ^= state_[0];
    state_[3] ^= state_[1];
    state_[1] ^= state_[2];
    state_[0] ^= state_[3];
    state_[2] ^= t;
    state_[3] = rotl(state_[3], 45);
    return result;
  }

  /// The generator's four state words: for code that runs several generators side by side (one
  /// per SIMD lane, sim/measurement.cpp) and writes each one's state back after.
  std::uint64_t (&words() noexcept)[4] { return state_; }

  /// Uniform on [0, 1) with 53 random bits.
  double uniform01() noexcept { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  /// Uniform on [lo, hi).
  double uniform(double lo, double hi) noexcept { return lo + (hi - lo) * uniform01(); }
  /// Standard normal (Box-Muller; both values of a pair are used).
  double normal() noexcept {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = uniform01();
    while (u1 <= 0.0) u1 = uniform01();
    const double u2 = uniform01();
    const double radius = std::sqrt(-2.0 * std::log(u1));
    const double angle = 2.0 * std::numbers::pi * u2;
    spare_ = radius * std::sin(angle);
    has_spare_ = true;
    return radius * std::cos(angle);
  }

 private:
  static constexpr std::uint64_t rotl(std::uint64_t x, int k) noexcept { return (x << k) | (x >> (64 - k)); }
  std::uint64_t state_[4]{};
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace dcoupling
