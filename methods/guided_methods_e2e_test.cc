// End to end on a tiny generated motion scene: `train-deblur` (tiny preset, shortened) makes the
// executors and the reward model, then deepdeblurrf and the four WS-NeRF configurations train
// through `RunMethod` as `wsnerf train` runs them: each finishes, its loss falls, results.json
// and telemetry are written with the controller's record, and the ablation switches change what
// is computed and learned.

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "core/json_config.h"
#include "core/testing.h"
#include "datasets/generator.h"
#include "methods/run_method.h"
#include "ws_nerf/deblur_training.h"
#include "ws_nerf/reward_model.h"
#include "ws_nerf/telemetry.h"
#include "ws_nerf/trainer.h"

namespace wsnerf {
namespace {
namespace fs = std::filesystem;

struct TinyData {
  std::string data, executors, scene;
};

const TinyData& Data() {
  static const TinyData data = [] {
    TinyData d;
    const std::string root = wsnerf::testing::MakeTempDir("guided_e2e");
    GeneratorOptions generator;
    generator.preset = "tiny";
    generator.splits = {BlurSplit::kMotion};
    generator.out_dir = root + "/data";
    generator.progress = false;
    generator.write_preview = false;
    Generate(generator);
    d.data = generator.out_dir;
    d.scene = d.data + "/motion/test/scene000";
    TrainDeblurRequest request;
    request.data_dir = d.data;
    request.out_dir = root + "/executors";
    request.preset = "tiny";
    request.overrides = {"n0_steps=40", "ng_steps=40"};
    TrainDeblur(request);
    d.executors = request.out_dir;
    return d;
  }();
  return data;
}

RunOutcome Train(const std::string& method, const std::string& out) {
  RunRequest request;
  request.method = method;
  request.scene_dir = Data().scene;
  request.out_dir = out;
  request.preset = "tiny";
  request.overrides = {"iterations=100", "checkpoint_every=50", "probe_every=50",
                       "sampler.num_patches=2", "trajectory.num_virtual_cameras=3",
                       "method_options.executors=" + Data().executors};
  // Two alternation cycles (one D refresh): each refresh renders all 29 training views.
  request.overrides.push_back("method_options.cycles.cycles=2");
  request.overrides.push_back("method_options.cycles.cycle_weights=[1,1]");
  if (method != "deepdeblurrf") {
    request.overrides.push_back("method_options.control_every=20");
    request.overrides.push_back("method_options.reward_views=2");
  }
  return RunMethod(request);
}

// One test case: CTest runs every case in its own process, and the data and executors are
// shared by all the checks below.
TEST(GuidedMethodsE2e, ExecutorsDeepDeblurRfWsNerfAndItsAblations) {
  EXPECT_TRUE(fs::exists(Data().executors + "/n0.safetensors"));
  EXPECT_TRUE(fs::exists(Data().executors + "/ng.safetensors"));
  EXPECT_TRUE(fs::exists(Data().executors + "/" + kRewardNiqeModelFile));
  const Json results = ReadJsonFile(Data().executors + "/results.json");
  std::printf("train-deblur tiny: %s\n", results.value("validation", Json()).value("mean", Json()).dump().c_str());

  // deepdeblurrf: guide loss only, D refreshed at the 4 cycle boundaries.
  const std::string out = wsnerf::testing::MakeTempDir("guided_ddrf");
  const RunOutcome outcome = Train("deepdeblurrf", out);
  const Json& r = outcome.results;
  EXPECT_TRUE(r["mean"]["psnr"].is_number());
  // The guide loss falls within the first cycle (steps 1-10 vs 41-50). Over the whole run it
  // need not: at step 50 D is refreshed by Ng from a 50-step field's render, a new target.
  double loss_10 = 0, loss_50 = 0;
  for (const Json& line : ReadTelemetry(TelemetryPath(out))) {
    if (line.contains("event") || !line.contains("loss_guide")) continue;
    if (line["step"] == 10) loss_10 = line["loss_guide"];
    if (line["step"] == 50) loss_50 = line["loss_guide"];
  }
  EXPECT_GT(loss_10, 0.0);
  EXPECT_LT(loss_50, loss_10);
  EXPECT_EQ(r["weights"]["guide"]["refreshes_done"], 1);  // 2 cycles: 1 boundary
  EXPECT_TRUE(r["weights"]["executors"].contains("folder") ||
              r["weights"]["executors"].is_object());
  EXPECT_GE(r["timings"]["hook_seconds"].get<double>(), 0.0);
  std::printf("deepdeblurrf tiny: PSNR %.2f, train %.1f s (hooks %.1f s)\n",
              r["mean"]["psnr"].get<double>(), r["timings"]["train_seconds"].get<double>(),
              r["timings"]["hook_seconds"].get<double>());

  std::map<std::string, Json> variants;
  for (const char* method :
       {"ws-nerf", "ws-nerf/no-world-state", "ws-nerf/no-mamba", "ws-nerf/no-fusion"}) {
    const std::string dir = wsnerf::testing::MakeTempDir("guided_wsnerf");
    const Json r = Train(method, dir).results;
    variants[method] = r;
    EXPECT_LT(r["training"]["last_loss"].get<double>(), r["training"]["first_loss"].get<double>())
        << method;
    EXPECT_TRUE(r["mean"]["psnr"].is_number()) << method;
    const Json& controller = r["weights"]["controller"];
    EXPECT_EQ(controller["control_steps"], 6) << method;  // step 0 + every 20 of 100
    EXPECT_EQ(controller["reward"]["block_size"], kRewardNiqeBlockSize) << method;
    int control_lines = 0;
    for (const Json& line : ReadTelemetry(TelemetryPath(dir))) {
      if (line.value("event", "") == "control") {
        ++control_lines;
        EXPECT_TRUE(line.contains("ctrl_reward") && line.contains("ctrl_confidence")) << method;
      }
    }
    EXPECT_EQ(control_lines, 5) << method;
    std::printf("%s tiny: PSNR %.2f, final C %.3f, train %.1f s (hooks %.1f s)\n", method,
                r["mean"]["psnr"].get<double>(), controller["final_confidence"].get<double>(),
                r["timings"]["train_seconds"].get<double>(),
                r["timings"]["hook_seconds"].get<double>());
  }
  EXPECT_EQ(variants["ws-nerf/no-fusion"]["weights"]["controller"]["final_routing"].size(), 1u);
  EXPECT_EQ(variants["ws-nerf"]["weights"]["controller"]["final_routing"].size(), 3u);
  EXPECT_EQ(variants["ws-nerf/no-world-state"]["weights"]["dinov2"], "unused (no-world-state)");
  // Every ablation changes what the field learned (its test PSNR), not only the records.
  const double full = variants["ws-nerf"]["mean"]["psnr"].get<double>();
  for (const char* method : {"ws-nerf/no-world-state", "ws-nerf/no-mamba", "ws-nerf/no-fusion"}) {
    EXPECT_NE(variants[method]["mean"]["psnr"].get<double>(), full) << method;
  }
}

}  // namespace
}  // namespace wsnerf
