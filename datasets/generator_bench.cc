// Generation time of one scene per split at the tiny and quick sizes (prints JSON lines).

#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>

#include "datasets/generator.h"

namespace wsnerf {
namespace {

void BM_GenerateScene(benchmark::State& state) {
  const char* preset = state.range(0) == 0 ? "tiny" : "quick";
  const BlurSplit split = AllBlurSplits()[state.range(1)];
  const std::string dir = (std::filesystem::temp_directory_path() / "wsnerf_bench_scene").string();
  GeneratorPreset p = GetGeneratorPreset(preset);
  double seconds = 0;
  int n = 0;
  for (auto _ : state) {
    auto t0 = std::chrono::steady_clock::now();
    GenerateOneScene(dir, split, false, 1, p, 34, 0, false);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++n;
  }
  std::filesystem::remove_all(dir);
  state.counters["seconds_per_scene"] = seconds / n;
  std::printf("{\"bench\":\"generate_scene\",\"preset\":\"%s\",\"split\":\"%s\",\"seconds\":%.3f}\n",
              preset, BlurSplitName(split).c_str(), seconds / n);
}
BENCHMARK(BM_GenerateScene)
    ->ArgsProduct({{0, 1}, {0, 1, 2, 3}})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

}  // namespace
}  // namespace wsnerf

BENCHMARK_MAIN();
