// Training throughput of the engine: rays/s (pixels x virtual cameras) of full training steps
// (sampling, ray generation with the trajectory, one Render call, loss, backward, Adam) with the
// BAD-NeRF blur model, n = 7 virtual cameras and 4096 pixels per step, and without blur model;
// each in float32 (the old path) and bf16 (mixed_precision.h). Besides rays/s each line reports
// where the CPU time went: the kernel's share (page faults), minor faults per step, and the
// process's peak resident memory so far. Prints one JSON line per configuration.

#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <cstdio>

#include "core/bench_reporter.h"
#include "core/testing.h"
#include "engine/trainer/trainer.h"
#include "engine/trainer/trainer_test_scene.h"

namespace wsnerf {
namespace {

const Scene& BenchScene() {
  static const Scene scene = [] {
    testing::PlaneSceneOptions options;
    options.width = 96;
    options.height = 64;
    options.blur_angle = 0.03;
    return testing::MakePlaneScene(wsnerf::testing::MakeTempDir("trainer_bench"), options);
  }();
  return scene;
}

double Seconds(const timeval& t) { return t.tv_sec + 1e-6 * t.tv_usec; }

// state.range(0): virtual cameras n; range(1): 32 = float32, 16 = bf16.
void BM_TrainStep(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const bool bf16 = state.range(1) == 16;
  TrainerOptions options;
  options.iterations = 1000;
  options.sampler.patch_size = 16;
  options.sampler.num_patches = 16;  // 4096 pixels, as the paper
  options.field.encoding.log2_table_size = 16;
  options.field.precision = bf16 ? "bf16" : "fp32";
  options.render.max_samples_per_ray = 64;
  options.render.stratified = true;
  options.blur_model = n > 1;
  options.trajectory.num_virtual_cameras = n;
  options.progress_interval_s = 1e9;
  Trainer trainer(BenchScene(), options, 1, "");
  // Untimed warm-up: the first steps page-fault the step's buffers in and run the occupancy
  // grid's first updates.
  for (int i = 0; i < 3; ++i) trainer.Step();
  const int64_t rays0 = trainer.rays_rendered();
  const double seconds0 = trainer.train_seconds();
  rusage before{}, after{};
  getrusage(RUSAGE_SELF, &before);
  int64_t steps = 0;
  for (auto _ : state) {
    trainer.Step();
    ++steps;
  }
  getrusage(RUSAGE_SELF, &after);
  const double rays_per_s = (trainer.rays_rendered() - rays0) / (trainer.train_seconds() - seconds0);
  const double user = Seconds(after.ru_utime) - Seconds(before.ru_utime);
  const double sys = Seconds(after.ru_stime) - Seconds(before.ru_stime);
  const double faults_per_step = double(after.ru_minflt - before.ru_minflt) / std::max<int64_t>(1, steps);
  state.counters["virtual_cameras"] = n;
  state.counters["precision_bits"] = bf16 ? 16 : 32;
  state.counters["rays_per_s"] = rays_per_s;
  state.counters["pixels_per_s"] = rays_per_s / n;
  state.counters["samples_per_ray"] = trainer.last_samples_per_ray();
  state.counters["marched_samples_per_ray"] = trainer.last_marched_per_ray();
  state.counters["kernel_time_fraction"] = sys / std::max(1e-9, user + sys);
  state.counters["minor_faults_per_step"] = faults_per_step;
  state.counters["peak_rss_mb"] = after.ru_maxrss / 1024.0;
}
// Peak memory is the process's: run one configuration per process (--benchmark_filter) to read
// it per configuration; the largest (n = 7) runs first.
BENCHMARK(BM_TrainStep)
    ->Args({7, 32})
    ->Args({7, 16})
    ->Args({1, 32})
    ->Args({1, 16})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(5);

// The line per configuration, from the counters above (so that it also reaches stderr when
// --benchmark_format keeps stdout a JSON document).
class TrainStepReporter : public JsonLineReporter {
 protected:
  std::string JsonLine(const Run& run) override {
    auto c = [&](const char* key) {
      auto it = run.counters.find(key);
      return it == run.counters.end() ? 0.0 : it->second.value;
    };
    char line[512];
    std::snprintf(line, sizeof(line),
                  "{\"bench\":\"train_step\",\"virtual_cameras\":%.0f,\"precision\":\"%s\","
                  "\"pixels_per_step\":4096,\"rays_per_s\":%.0f,\"pixels_per_s\":%.0f,"
                  "\"samples_per_ray\":%.2f,\"marched_samples_per_ray\":%.2f,"
                  "\"kernel_time_fraction\":%.3f,\"minor_faults_per_step\":%.0f,"
                  "\"peak_rss_mb\":%.0f,\"threads\":%d}",
                  c("virtual_cameras"), c("precision_bits") == 16 ? "bf16" : "fp32", c("rays_per_s"),
                  c("pixels_per_s"), c("samples_per_ray"), c("marched_samples_per_ray"),
                  c("kernel_time_fraction"), c("minor_faults_per_step"), c("peak_rss_mb"),
                  at::get_num_threads());
    return line;
  }
};

}  // namespace
}  // namespace wsnerf

int main(int argc, char** argv) {
  wsnerf::TrainStepReporter reporter;
  return wsnerf::RunBenchmarks(argc, argv, reporter);
}
