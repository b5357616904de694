// Tiny end-to-end training runs on the analytic plane scene (a few hundred iterations at most):
// the loss must fall and the test-view PSNR must beat the initial one; also prints the training
// throughput with n = 7 virtual cameras (bad-nerf) and K = 5 kernel points (deblur-nerf) as JSON
// lines.

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "core/json_config.h"
#include "core/testing.h"
#include "datasets/scene_io.h"
#include "engine/trainer/trainer_test_scene.h"
#include "methods/run_method.h"

namespace wsnerf {
namespace {

std::string BlurryPlaneScene() {
  static const std::string dir = [] {
    const std::string d = wsnerf::testing::MakeTempDir("e2e_scene") + "/planes/blurry";
    testing::PlaneSceneOptions options;
    options.width = 48;
    options.height = 32;
    options.blur_angle = 0.04;
    options.blur_shift = 0.03;
    Scene scene = testing::MakePlaneScene(d, options);
    WriteScenePoseFiles(d, scene);
    return d;
  }();
  return dir;
}

TEST(TrainE2e, NerfReducesLossAndBeatsInitialPsnr) {
  RunRequest request;
  request.method = "nerf";
  request.scene_dir = BlurryPlaneScene();
  request.out_dir = wsnerf::testing::MakeTempDir("e2e_nerf");
  request.preset = "tiny";
  request.overrides = {"iterations=250", "sampler.num_patches=2", "probe_every=125"};
  RunOutcome outcome = RunMethod(request);
  const Json& training = outcome.results["training"];
  std::printf("nerf: loss %.5f -> %.5f, probe PSNR %.2f -> %.2f dB, test PSNR %.2f, %.1f s\n",
              training["first_loss"].get<double>(), training["last_loss"].get<double>(),
              training["first_probe_psnr"].get<double>(), training["last_probe_psnr"].get<double>(),
              outcome.results["mean"]["psnr"].get<double>(),
              outcome.results["timings"]["train_seconds"].get<double>());
  // Measured (2 cores, shared): loss 0.0303 -> 0.0156 (x0.52), probe PSNR 14.18 -> 16.04 dB
  // (+1.86), test PSNR 16.16 (+1.98 over the first probe), 8.3 s of training.
  EXPECT_LT(training["last_loss"].get<double>(), 0.65 * training["first_loss"].get<double>());
  EXPECT_GT(training["last_probe_psnr"].get<double>(),
            training["first_probe_psnr"].get<double>() + 1.5);
  EXPECT_GT(outcome.results["mean"]["psnr"].get<double>(),
            training["first_probe_psnr"].get<double>() + 1.5);
}

TEST(TrainE2e, BadNerfWithSevenVirtualCamerasTrains) {
  RunRequest request;
  request.method = "bad-nerf";
  request.scene_dir = BlurryPlaneScene();
  request.out_dir = wsnerf::testing::MakeTempDir("e2e_bad_nerf");
  request.preset = "tiny";
  // 100 iterations: at 30 the loss fell by 0.5% (0.03002 -> 0.02988, +0.28 dB), within noise.
  request.overrides = {"iterations=100", "trajectory.num_virtual_cameras=7",
                       "sampler.num_patches=1", "probe_every=100"};
  RunOutcome outcome = RunMethod(request);
  const Json& training = outcome.results["training"];
  const Json& timings = outcome.results["timings"];
  std::printf("{\"bench\":\"train_e2e\",\"method\":\"bad-nerf\",\"virtual_cameras\":7,"
              "\"pixels_per_iteration\":%d,\"rays_per_s\":%.0f,\"train_seconds\":%.2f,"
              "\"iterations\":%d,\"first_loss\":%.5f,\"last_loss\":%.5f,"
              "\"first_probe_psnr\":%.3f,\"last_probe_psnr\":%.3f}\n",
              training["rays_per_iteration"].get<int>() / 7,
              timings["rays_per_second"].get<double>(), timings["train_seconds"].get<double>(),
              training["iterations"].get<int>(), training["first_loss"].get<double>(),
              training["last_loss"].get<double>(), training["first_probe_psnr"].get<double>(),
              training["last_probe_psnr"].get<double>());
  EXPECT_EQ(training["virtual_cameras"], 7);
  // Measured at 100 iterations: loss 0.02992 -> 0.02681 (x0.896), probe PSNR 14.18 -> 14.79 dB
  // (+0.61), test PSNR 14.78 (+0.60); 60 iterations gave x0.95 and +0.47 dB. The bounds keep about
  // half of each measured change.
  EXPECT_LT(training["last_loss"].get<double>(), 0.95 * training["first_loss"].get<double>());
  EXPECT_GT(training["last_probe_psnr"].get<double>(),
            training["first_probe_psnr"].get<double>() + 0.3);
  EXPECT_GT(outcome.results["mean"]["psnr"].get<double>(),
            training["first_probe_psnr"].get<double>() + 0.3);
}

TEST(TrainE2e, DeblurNerfWithFivePointKernelTrains) {
  RunRequest request;
  request.method = "deblur-nerf";
  request.scene_dir = BlurryPlaneScene();
  request.out_dir = wsnerf::testing::MakeTempDir("e2e_deblur_nerf");
  request.preset = "tiny";
  // The tiny preset keeps the official kernel rate (5e-4); 100 iterations as bad-nerf above.
  request.overrides = {"iterations=100", "sampler.num_patches=1", "probe_every=100"};
  RunOutcome outcome = RunMethod(request);
  const Json& training = outcome.results["training"];
  const Json& timings = outcome.results["timings"];
  std::printf("{\"bench\":\"train_e2e\",\"method\":\"deblur-nerf\",\"kernel_points\":5,"
              "\"pixels_per_iteration\":%d,\"rays_per_s\":%.0f,\"train_seconds\":%.2f,"
              "\"iterations\":%d,\"first_loss\":%.5f,\"last_loss\":%.5f,"
              "\"first_probe_psnr\":%.3f,\"last_probe_psnr\":%.3f,\"test_psnr\":%.3f}\n",
              training["rays_per_iteration"].get<int>() / 5,
              timings["rays_per_second"].get<double>(), timings["train_seconds"].get<double>(),
              training["iterations"].get<int>(), training["first_loss"].get<double>(),
              training["last_loss"].get<double>(), training["first_probe_psnr"].get<double>(),
              training["last_probe_psnr"].get<double>(),
              outcome.results["mean"]["psnr"].get<double>());
  EXPECT_EQ(training["blur_kernel"], "dsk");
  EXPECT_EQ(training["kernel_points"], 5);
  EXPECT_EQ(training["virtual_cameras"], 1);
  EXPECT_EQ(training["rays_per_iteration"], 256 * 5);
  // Measured at 100 iterations: loss 0.02996 -> 0.02695 (x0.90), probe PSNR 14.18 -> 14.79 dB
  // (+0.62), test PSNR 14.78 (+0.60); 12.6 s of CPU time (2 min of wall time on a machine loaded
  // 4x). The bounds keep about half of each measured change, as bad-nerf's.
  EXPECT_LT(training["last_loss"].get<double>(), 0.95 * training["first_loss"].get<double>());
  EXPECT_GT(training["last_probe_psnr"].get<double>(),
            training["first_probe_psnr"].get<double>() + 0.3);
  EXPECT_GT(outcome.results["mean"]["psnr"].get<double>(),
            training["first_probe_psnr"].get<double>() + 0.3);
}

}  // namespace
}  // namespace wsnerf
