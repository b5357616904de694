// Peak memory must not grow with the number of steps: the `wsnerf` program (its allocator
// included, apps/main.cc) trains bad-nerf, the method that grew most, on a tiny generated motion
// scene at 300 and at 1200 steps, the two runs side by side with one thread each as on the
// 2-core CI machine, and the 4x run's peak (results.json timings.peak_memory_bytes, the
// process's max RSS) must stay within 25% of the 1x run's (the bar).
// Measured here: with glibc's heap 0.46 -> 1.25 GB (2.7x: fragmentation, free heap bytes
// 187 -> 589 MB while in-use bytes went 80 -> 103 MB); with jemalloc 0.42 -> 0.47 GB (1.13x).

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "core/json_config.h"
#include "core/testing.h"

namespace wsnerf {
namespace {

using testing::RunCommand;

TEST(PeakMemoryE2eTest, BadNerfPeakStaysFlatOverFourTimesTheSteps) {
  const std::string dir = testing::MakeTempDir("peak_memory_e2e");
  const std::string exe = WSNERF_EXE;
  auto r = RunCommand(exe + " generate --preset tiny --split motion --train-scenes 0 --quiet "
                            "--no-preview --out " + dir + "/data");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string scene = dir + "/data/motion/test/scene000";
  auto train = [&](int steps) {
    return exe + " train --method bad-nerf --threads 1 --scene " + scene + " --out " + dir +
           "/run" + std::to_string(steps) + " --set iterations=" + std::to_string(steps) +
           " > " + dir + "/log" + std::to_string(steps) + ".txt 2>&1";
  };
  r = RunCommand("(" + train(300) + ") & a=$!; (" + train(1200) + "); b=$?; wait $a; a=$?; "
                 "exit $((a | b))");
  ASSERT_EQ(r.exit_code, 0) << r.output << testing::ReadText(dir + "/log1200.txt");
  const Json short_run = ReadJsonFile(dir + "/run300/results.json");
  const Json long_run = ReadJsonFile(dir + "/run1200/results.json");
  EXPECT_EQ(long_run["training"]["iterations"], 1200);
  EXPECT_EQ(long_run["environment"]["allocator"].get<std::string>().rfind("jemalloc", 0), 0u)
      << long_run["environment"];
  const double peak_short = short_run["timings"]["peak_memory_bytes"].get<double>();
  const double peak_long = long_run["timings"]["peak_memory_bytes"].get<double>();
  EXPECT_LT(peak_long, 1.25 * peak_short)
      << "peak at 1200 steps " << peak_long / 1e9 << " GB, at 300 steps " << peak_short / 1e9;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace wsnerf
