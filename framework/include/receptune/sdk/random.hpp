#pragma once
// Portable random numbers for optimizers (part of the installed optimizer SDK).
// std::mt19937_64 is fully specified by the C++ standard, its distributions are not (libstdc++
// and libc++ differ), so uniform / normal / index are defined here and a seed gives the same
// stream on every platform and compiler.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <random>

namespace receptune::sdk {

class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  /// Uniform in [0, 1), 53 random bits.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  /// Standard normal (Box-Muller; the second value of each pair is kept for the next call).
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - uniform();  // (0, 1]: log is finite
    const double u2 = uniform();
    const double radius = std::sqrt(-2.0 * std::log(u1));
    const double angle = 6.283185307179586476925 * u2;
    spare_ = radius * std::sin(angle);
    has_spare_ = true;
    return radius * std::cos(angle);
  }
  /// Uniform integer in [0, n), unbiased (rejection of the incomplete top range). n >= 1.
  std::size_t index(std::size_t n) {
    const std::uint64_t range = static_cast<std::uint64_t>(n);
    const std::uint64_t limit = UINT64_MAX - UINT64_MAX % range;  // a multiple of range
    std::uint64_t draw = engine_();
    while (draw >= limit) draw = engine_();
    return static_cast<std::size_t>(draw % range);
  }
  bool chance(double p) { return uniform() < p; }
  /// A raw 64-bit draw (to derive independent sub-seeds).
  std::uint64_t bits() { return engine_(); }

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

/// A well-mixed seed for stream `stream` of a run seeded `seed` (SplitMix64 finaliser), so that
/// sub-streams (seeding, restarts, threads) never coincide with the run's own stream.
inline std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

}  // namespace receptune::sdk
