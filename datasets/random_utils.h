#pragma once
// Small deterministic hashing and RNG helpers of the generator (internal). Pixel-level random
// numbers come from a counter-based hash of (seed, stream, index), never from a shared generator,
// so that renders do not depend on the thread count or scheduling.

#include <cmath>
#include <cstdint>
#include <random>

#include "core/seed.h"

namespace wsnerf::internal {

using ::wsnerf::SplitMix64;
inline uint64_t HashCombine(uint64_t a, uint64_t b) { return SplitMix64(a ^ SplitMix64(b)); }
inline uint64_t HashCombine(uint64_t a, uint64_t b, uint64_t c) {
  return HashCombine(HashCombine(a, b), c);
}

// Minimal counter RNG (SplitMix64 sequence): cheap to seed per pixel.
class PixelRng {
 public:
  explicit PixelRng(uint64_t seed) : state_(seed) {}
  uint64_t NextU64() {
    const uint64_t z = SplitMix64(state_);
    state_ += 0x9E3779B97F4A7C15ULL;
    return z;
  }
  // Uniform in [0, 1).
  double Uniform() { return static_cast<double>(NextU64() >> 11) * (1.0 / 9007199254740992.0); }

 private:
  uint64_t state_;
};

// Uniform in [lo, hi) from a std engine, implemented here (not std::uniform_real_distribution)
// so that the numbers are the same with every standard library.
template <typename Engine>
double UniformReal(Engine& engine, double lo, double hi) {
  double u = static_cast<double>(engine() >> 11) * (1.0 / 9007199254740992.0);
  return lo + (hi - lo) * u;
}
template <typename Engine>
int UniformInt(Engine& engine, int lo, int hi) {  // inclusive
  return lo + static_cast<int>(engine() % static_cast<uint64_t>(hi - lo + 1));
}
// Standard normal by Box-Muller (portable).
template <typename Engine>
double Normal(Engine& engine, double mean, double stddev) {
  double u1 = UniformReal(engine, 0.0, 1.0);
  double u2 = UniformReal(engine, 0.0, 1.0);
  if (u1 < 1e-300) u1 = 1e-300;
  return mean + stddev * std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

}  // namespace wsnerf::internal
