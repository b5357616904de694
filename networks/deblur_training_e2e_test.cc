// `wsnerf train-deblur` end to end on freshly generated tiny data (128x96): the tiny preset's
// required outcome (N0 and Ng beat the blurry input; Ng fed a good render, the proxy of the GT,
// beats N0), and the bootstrap render input (radiance fields fitted to N0's outputs). Minutes on
// 2 cores (generation, training, radiance-field fits), hence the e2e label.

#include <gtest/gtest.h>

#include <chrono>

#include <filesystem>

#include "core/testing.h"
#include "datasets/generator.h"
#include "networks/deblur_training.h"

namespace wsnerf {
namespace {
namespace fs = std::filesystem;

// Measured (seed 0, tiny data of seed 0, 2 cores) with the wide proxy ranges of
// ProxyRenderOptions: blurry 17.59, N0 19.07, Ng(proxy) 19.47 dB on the 12 held-out views, i.e.
// margins of 1.48 dB (N0 over blurry) and 0.40 dB (Ng over N0; 1.62 with the earlier narrow
// ranges, whose proxies were closer to the GT); each threshold is about half of its margin.
constexpr double kTinyN0Margin = 0.7;
constexpr double kTinyNgMargin = 0.2;
// Bootstrap renders of the shortened run below: measured 14.38 dB vs GT on the training views
// (worse than the blurry input's 17.83: a 100-iteration field), Ng(bootstrap) 19.23 dB.
constexpr double kBootRenderMin = 12.0;

std::string GenerateTiny(const std::string& dir, const std::vector<BlurSplit>& splits) {
  GeneratorOptions g;
  g.preset = "tiny";
  g.splits = splits;
  g.test_scenes = 0;  // train-deblur never reads test scenes
  g.out_dir = dir;
  g.write_preview = false;
  g.progress = false;
  Generate(g);
  return dir;
}

TEST(DeblurTrainingE2e, TinyPresetBeatsTheBlurryInput) {
  const std::string dir = testing::MakeTempDir("deblur_e2e");
  TrainDeblurRequest request;
  request.data_dir =
      GenerateTiny(dir + "/data", {BlurSplit::kMotion, BlurSplit::kDefocus, BlurSplit::kSb});
  request.out_dir = dir + "/run";
  request.preset = "tiny";
  const auto start = std::chrono::steady_clock::now();
  const TrainDeblurOutcome outcome = TrainDeblur(request);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(outcome.finished);
  const Json& mean = outcome.results["validation"]["mean"];
  const double blurry = mean["blurry"], n0 = mean["n0"], ng = mean["ng_proxy"];
  std::printf("tiny validation PSNR: blurry %.2f  N0 %.2f  Ng(proxy) %.2f  Ng(blurry) %.2f dB\n",
              blurry, n0, ng, mean["ng_blurry"].get<double>());
  EXPECT_EQ(mean["views"], 12);  // 3 scenes x 4 held-out views
  EXPECT_GT(n0, blurry + kTinyN0Margin);
  EXPECT_GT(ng, n0 + kTinyNgMargin);
  // Timings are recorded as what they are: each stage took some time, and the two stages fit
  // inside the call's own wall time (no absolute bound: a loaded machine ran this 8x slower).
  const Json& t = outcome.results["timings"];
  const double n0_s = t["n0_train_seconds"], ng_s = t["ng_train_seconds"];
  EXPECT_GT(n0_s, 0.0);
  EXPECT_GT(ng_s, 0.0);
  EXPECT_LE(n0_s + ng_s, wall);
  // A second call is a no-op that returns the stored results.
  const TrainDeblurOutcome again = TrainDeblur(request);
  EXPECT_TRUE(again.skipped);
  EXPECT_EQ(again.results, outcome.results);
  fs::remove_all(dir);
}

TEST(DeblurTrainingE2e, BootstrapRendersFeedNg) {
  // Radiance fields fitted to N0's outputs give Ng's render inputs; their renders are cached
  // per scene (a resumed run reuses them) and their quality is recorded.
  const std::string dir = testing::MakeTempDir("deblur_e2e_bootstrap");
  TrainDeblurRequest request;
  request.data_dir = GenerateTiny(dir + "/data", {BlurSplit::kMotion});
  request.out_dir = dir + "/run";
  request.preset = "tiny";
  request.render_input = "bootstrap";
  // Shorter than the preset (150 / 150 steps, 150 field iterations) to keep CI small.
  request.overrides = {"n0_steps=100", "ng_steps=100", "bootstrap_trainer.iterations=100"};
  const TrainDeblurOutcome outcome = TrainDeblur(request);
  ASSERT_TRUE(outcome.finished);
  const Json& r = outcome.results;
  EXPECT_EQ(r["render_input"], "bootstrap");
  const Json& mean = r["validation"]["mean"];
  std::printf(
      "tiny bootstrap validation PSNR: blurry %.2f  N0 %.2f  Ng(bootstrap) %.2f  "
      "Ng(proxy) %.2f dB; bootstrap %.1f s\n",
      mean["blurry"].get<double>(), mean["n0"].get<double>(), mean["ng_bootstrap"].get<double>(),
      mean["ng_proxy"].get<double>(), r["timings"]["bootstrap_seconds"].get<double>());
  const Json& scene = r["training"]["bootstrap"]["motion/train/scene000"];
  std::printf("bootstrap render PSNR vs GT (training views): %.2f dB\n",
              scene["render_psnr_vs_gt"].get<double>());
  EXPECT_TRUE(fs::exists(scene["file"].get<std::string>()));
  // Renders are sRGB images of the scene (not linear radiance, not noise).
  EXPECT_GT(scene["render_psnr_vs_gt"].get<double>(), kBootRenderMin);
  EXPECT_GT(mean["ng_bootstrap"].get<double>(), mean["blurry"].get<double>());
  // The resolved config holds the complete radiance-field options.
  const Json config = ReadJsonFile(request.out_dir + "/config.json");
  EXPECT_TRUE(config["options"]["bootstrap_trainer"].contains("field"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace wsnerf
