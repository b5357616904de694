#pragma once
// One seed for libtorch's generators and the standard RNGs of this project.

#include <cstdint>
#include <random>

namespace wsnerf {

void SeedEverything(uint64_t seed);
// A std::mt19937_64 derived from the global seed and a stream name, so that independent parts
// draw independent but reproducible numbers.
std::mt19937_64 MakeRng(uint64_t seed, const char* stream);

}  // namespace wsnerf
