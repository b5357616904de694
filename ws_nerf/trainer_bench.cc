// Training throughput of the engine: rays/s (pixels x virtual cameras) of full training steps
// (sampling, ray generation with the trajectory, one Render call, loss, backward, Adam) with the
// BAD-NeRF blur model, n = 7 virtual cameras and 4096 pixels per step, and without blur model.
// Prints one JSON line per configuration.

#include <benchmark/benchmark.h>

#include <cstdio>

#include "core/bench_reporter.h"
#include "core/testing.h"
#include "ws_nerf/trainer.h"
#include "ws_nerf/trainer_test_scene.h"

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

void BM_TrainStep(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  TrainerOptions options;
  options.iterations = 1000;
  options.sampler.patch_size = 16;
  options.sampler.num_patches = 16;  // 4096 pixels, as the paper
  options.field.encoding.log2_table_size = 16;
  options.render.max_samples_per_ray = 64;
  options.render.stratified = true;
  options.blur_model = n > 1;
  options.trajectory.num_virtual_cameras = n;
  options.progress_interval_s = 1e9;
  Trainer trainer(BenchScene(), options, 1, "");
  for (int i = 0; i < 40; ++i) trainer.Step();  // let the occupancy grid find the plane
  const int64_t rays0 = trainer.rays_rendered();
  const double seconds0 = trainer.train_seconds();
  for (auto _ : state) trainer.Step();
  const double rays_per_s = (trainer.rays_rendered() - rays0) / (trainer.train_seconds() - seconds0);
  state.counters["rays_per_s"] = rays_per_s;
  state.counters["pixels_per_s"] = rays_per_s / n;
  std::printf("{\"bench\":\"train_step\",\"virtual_cameras\":%d,\"pixels_per_step\":4096,"
              "\"rays_per_s\":%.0f,\"pixels_per_s\":%.0f,\"samples_per_ray\":%.2f,"
              "\"marched_samples_per_ray\":%.2f,\"threads\":%d}\n",
              n, rays_per_s, rays_per_s / n, trainer.last_samples_per_ray(),
              trainer.last_marched_per_ray(), at::get_num_threads());
}
BENCHMARK(BM_TrainStep)->Arg(7)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(5);

}  // namespace
}  // namespace wsnerf

WSNERF_BENCHMARK_MAIN();
