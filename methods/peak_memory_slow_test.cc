// Every native method's peak memory at 4x the steps within 25% of its peak at 1x (issue 27), on
// the tiny motion scene at one thread, 300 against 1200 steps (label `slow`: about 20 min on 2
// cores; CI runs the sharp-oracle case of peak_memory_test.cc). The guided methods use tiny
// executors trained here on one generated training scene. Run it with
//   ctest --test-dir build -L slow -R PeakMemorySlow --output-on-failure
// Measured with the cache (this 2-core machine, 300 -> 1200 steps, GB): nerf 0.475 -> 0.504,
// bad-nerf 0.504 -> 0.541, deblur-nerf 0.515 -> 0.541, sharp-oracle 0.480 -> 0.518, deepdeblurrf
// 0.489 -> 0.530, ws-nerf 0.625 -> 0.661 (x1.05-1.08); with glibc's heap
// (WSNERF_CPU_ALLOCATOR=default) nerf x1.33, sharp-oracle x1.69, deepdeblurrf x1.72, deblur-nerf
// x1.88, bad-nerf x1.94, ws-nerf x1.99.

#include <filesystem>
#include <string>

#include "core/testing.h"
#include "methods/peak_memory_testing.h"

namespace wsnerf {
namespace {

class PeakMemorySlowTest : public ::testing::TestWithParam<std::string> {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(testing::MakeTempDir("peak_memory"));
    auto r = testing::Wsnerf("generate --preset tiny --split motion --train-scenes 1 --no-preview "
                             "--quiet --threads 1 --out " + *dir_ + "/data");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    r = testing::Wsnerf("train-deblur --preset tiny --threads 1 --data " + *dir_ + "/data --out " +
                        *dir_ + "/executors");
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*dir_);
    delete dir_;
  }
  static inline std::string* dir_ = nullptr;
};

TEST_P(PeakMemorySlowTest, FourTimesTheStepsPeakWithinAQuarterMore) {
  const std::string method = GetParam();
  const std::string scene = *dir_ + "/data/motion/test/scene000";
  const std::string extra = " --set method_options.executors=" + *dir_ + "/executors";
  const bool guided = method == "deepdeblurrf" || method.rfind("ws-nerf", 0) == 0;
  std::string name = method;
  for (char& c : name) c = c == '/' ? '_' : c;
  const auto one = testing::TrainAndReadPeak(scene, *dir_ + "/" + name + "_300", method, 300,
                                             guided ? extra : "");
  const auto four = testing::TrainAndReadPeak(scene, *dir_ + "/" + name + "_1200", method, 1200,
                                              guided ? extra : "");
  std::printf("%s peak: 300 steps %.3f GB, 1200 steps %.3f GB (x%.3f)\n", method.c_str(),
              one.peak_gb, four.peak_gb, four.peak_gb / one.peak_gb);
  EXPECT_LE(four.peak_gb, 1.25 * one.peak_gb);
}

INSTANTIATE_TEST_SUITE_P(NativeMethods, PeakMemorySlowTest,
                         ::testing::Values("nerf", "bad-nerf", "deblur-nerf", "sharp-oracle",
                                           "deepdeblurrf", "ws-nerf"),
                         [](const auto& info) {
                           std::string n = info.param;
                           for (char& c : n) c = c == '-' ? '_' : c;
                           return n;
                         });

}  // namespace
}  // namespace wsnerf
