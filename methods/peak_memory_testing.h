#pragma once
// For the peak-memory tests (issue 27: memory flat over steps): one `wsnerf train` process at one
// thread, its results.json's peak RSS and the CPU allocator's record. Each run is its own process
// because a peak is per process.

#include <gtest/gtest.h>

#include <cstdint>
#include <string>

#include "core/json_config.h"
#include "core/testing.h"

namespace wsnerf::testing {

struct TrainPeak {
  double peak_gb = 0;          // timings.peak_memory_bytes
  std::string allocator;       // environment.cpu_allocator.name
  int64_t mapped_blocks = -1;  // environment.cpu_allocator.mapped_blocks (the cache's)
};

// `extra`: more options, e.g. " --set method_options.executors=DIR".
inline TrainPeak TrainAndReadPeak(const std::string& scene, const std::string& out,
                                  const std::string& method, int steps,
                                  const std::string& extra = "") {
  const auto r = Wsnerf("train --method " + method + " --scene " + scene + " --out " + out +
                        " --threads 1 --set iterations=" + std::to_string(steps) + extra);
  TrainPeak peak;
  EXPECT_EQ(r.exit_code, 0) << r.output;
  if (r.exit_code != 0) return peak;
  const Json results = ReadJsonFile(out + "/results.json");
  peak.peak_gb = results.at("timings").at("peak_memory_bytes").get<double>() / 1e9;
  const Json& allocator = results.at("environment").at("cpu_allocator");
  peak.allocator = allocator.at("name").get<std::string>();
  peak.mapped_blocks = allocator.value("mapped_blocks", int64_t{-1});
  return peak;
}

}  // namespace wsnerf::testing
