#include "core/seed.h"

#include <ATen/Context.h>
#include <ATen/core/Generator.h>

#include <cstdlib>
#include <string>

namespace wsnerf {

void SeedEverything(uint64_t seed) {
  at::manual_seed(seed);
  std::srand(static_cast<unsigned>(seed));
}

std::mt19937_64 MakeRng(uint64_t seed, const char* stream) {
  // FNV-1a of the stream name, mixed with the seed.
  uint64_t h = 1469598103934665603ull;
  for (const char* p = stream; *p != '\0'; ++p) h = (h ^ static_cast<unsigned char>(*p)) * 1099511628211ull;
  return std::mt19937_64(SplitMix64(seed + h));
}

}  // namespace wsnerf
