#pragma once
// What the train-deblur files (networks/deblur_*.cc) share: the random stream seeds, the clock
// and the run folder's paths. Internal to networks/.

#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>

#include "core/error.h"
#include "core/seed.h"

namespace wsnerf::deblur {

inline constexpr const char* kCommandName = "train-deblur";

using Clock = std::chrono::steady_clock;
inline double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// SplitMix64 decorrelates the (seed, stage, step, sample) tuples the random streams start from.
inline uint64_t Mix(uint64_t x) { return SplitMix64(x); }
// Each step's crops and noise are a function of (seed, stage, step) only: a resumed run draws
// what an uninterrupted one would.
inline uint64_t StreamSeed(uint64_t seed, uint64_t stage, uint64_t step, uint64_t item = 0) {
  return Mix(Mix(Mix(seed) ^ (stage * 0x632BE59BD9B4E019ull)) ^ step) ^ Mix(item + 17);
}

inline void CheckNonNegative(double v, const char* name) {
  WSNERF_USER_CHECK(std::isfinite(v) && v >= 0, name, " must be finite and >= 0, got ", v);
}

// <dir>/<stage>.safetensors: a finished stage's weights (official NAFNet key names).
inline std::string WeightsPath(const std::string& dir, const std::string& stage) {
  return (std::filesystem::path(dir) / (stage + ".safetensors")).string();
}

}  // namespace wsnerf::deblur
