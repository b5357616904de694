// Micro-benchmarks of the image vocabulary: sRGB conversion and PNG decode of a 600x400 image.

#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>

#include "core/bench_reporter.h"
#include "core/image_io.h"

namespace wsnerf {
namespace {

constexpr int kWidth = 600, kHeight = 400;

void BM_SrgbToLinear(benchmark::State& state) {
  at::Tensor srgb = at::rand({kHeight, kWidth, 3});
  for (auto _ : state) benchmark::DoNotOptimize(SrgbToLinear(srgb));
  state.counters["Mpix_per_s"] = benchmark::Counter(kWidth * kHeight * 1e-6,
                                                    benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_SrgbToLinear)->Unit(benchmark::kMillisecond);

void BM_PngDecode(benchmark::State& state) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "wsnerf_bench_600x400.png").string();
  WriteImage(path, {at::rand({kHeight, kWidth, 3}), ColorSpace::kSrgb});
  for (auto _ : state) benchmark::DoNotOptimize(ReadImage(path));
  state.counters["Mpix_per_s"] = benchmark::Counter(kWidth * kHeight * 1e-6,
                                                    benchmark::Counter::kIsIterationInvariantRate);
  std::filesystem::remove(path);
}
BENCHMARK(BM_PngDecode)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace wsnerf

WSNERF_BENCHMARK_MAIN()
