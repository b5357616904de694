#pragma once
// One seed for libtorch's generators and the standard RNGs of this project.

#include <cstdint>
#include <random>

namespace wsnerf {

void SeedEverything(uint64_t seed);
// A std::mt19937_64 derived from the global seed and a stream name, so that independent parts
// draw independent but reproducible numbers.
std::mt19937_64 MakeRng(uint64_t seed, const char* stream);

// The SplitMix64 step (Steele, Lea, Flood 2014): adds the golden-ratio increment, then mixes.
// Decorrelates nearby seeds and counters, e.g. (seed, stream, index) tuples.
inline uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

}  // namespace wsnerf
