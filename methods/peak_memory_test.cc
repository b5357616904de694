// A run's peak memory does not grow with its length (issue 27): sharp-oracle on the tiny motion
// scene, one thread, at 300 and at 1200 steps, each its own `wsnerf train` process. With glibc's
// heap holding every large tensor (mmap and trimming off) the peak grew with the steps as the
// sizes of a step's tensors wandered with occupancy; libtorch's large tensors now come from
// core/caching_cpu_allocator.h. Measured (this 2-core machine): with the cache 0.480 -> 0.518 GB
// (x1.08), 27 blocks mapped in both runs; with WSNERF_CPU_ALLOCATOR=default 0.438 -> 0.742 GB
// (x1.69; x1.59-1.71 over three repeats). The bar is the issue's: 4x the steps within 25%.

#include "datasets/tiny_scene_test_fixture.h"
#include "methods/peak_memory_testing.h"

namespace wsnerf {
namespace {

using PeakMemoryTest = TinyMotionSceneTest;

TEST_F(PeakMemoryTest, SharpOracleAtFourTimesTheStepsPeaksWithinAQuarterMore) {
  const auto one = testing::TrainAndReadPeak(Scene(), *dir_ + "/so_300", "sharp-oracle", 300);
  const auto four = testing::TrainAndReadPeak(Scene(), *dir_ + "/so_1200", "sharp-oracle", 1200);
  std::printf("sharp-oracle peak: 300 steps %.3f GB (%lld blocks), 1200 steps %.3f GB (%lld)\n",
              one.peak_gb, static_cast<long long>(one.mapped_blocks), four.peak_gb,
              static_cast<long long>(four.mapped_blocks));
  EXPECT_EQ(one.allocator, "cache");
  EXPECT_LE(four.peak_gb, 1.25 * one.peak_gb);
  // Once a run's sizes are cached it maps nothing more (equal in every method measured).
  EXPECT_LE(four.mapped_blocks, one.mapped_blocks + 2);
}

}  // namespace
}  // namespace wsnerf
