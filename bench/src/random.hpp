// A seeded random source whose values are the same on every standard library
// (std::uniform_real_distribution is not specified bit-exactly; mt19937_64 is).
#pragma once

#include <cstdint>
#include <random>

namespace pathkd::bench {

/// Seeded generator of uniform doubles and integers.
class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}
  /// Uniform in [0, 1), 53 random bits.
  double uniform() { return double(engine_() >> 11) * 0x1.0p-53; }
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [0, n), n > 0 (multiply-shift; bias below 2^-32 for n < 2^32).
  uint64_t below(uint64_t n) {
    __extension__ typedef unsigned __int128 Wide;  // a GCC and Clang extension (-Wpedantic)
    return static_cast<uint64_t>((static_cast<Wide>(engine_()) * n) >> 64);
  }

 private:
  std::mt19937_64 engine_;
};

}  // namespace pathkd::bench
