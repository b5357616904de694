// End to end on a tiny generated motion scene: `train-deblur` (tiny preset, shortened) makes the
// executors and the reward model, then deepdeblurrf and the four WS-NeRF configurations train
// through `RunMethod` as `wsnerf train` runs them: each finishes, its loss falls, results.json
// and telemetry are written with the controller's record, and the ablation switches change what
// is computed and learned.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "core/json_config.h"
#include "core/sha256.h"
#include "core/testing.h"
#include "datasets/generator.h"
#include "engine/trainer/telemetry.h"
#include "engine/trainer/trainer.h"
#include "methods/guide_damping_testing.h"
#include "methods/run_method.h"
#include "networks/deblur_training.h"
#include "networks/reward_model.h"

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

RunOutcome Train(const std::string& method, const std::string& out,
                 const std::vector<std::string>& more_overrides = {}) {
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
  request.overrides.insert(request.overrides.end(), more_overrides.begin(), more_overrides.end());
  return RunMethod(request);
}

// The lines of one kind: control events or training steps (with `key`).
std::vector<Json> ControlLines(const std::vector<Json>& telemetry) {
  std::vector<Json> out;
  for (const Json& line : telemetry)
    if (line.value("event", "") == "control") out.push_back(line);
  return out;
}
std::vector<Json> StepLines(const std::vector<Json>& telemetry, const char* key) {
  std::vector<Json> out;
  for (const Json& line : telemetry)
    if (!line.contains("event") && line.contains(key)) out.push_back(line);
  return out;
}

// Each ablation removes exactly its part (SPEC 6 "Ablations"), seen in what the run records.
void CheckWhatEachAblationRemoves(const std::map<std::string, Json>& variants,
                                  const std::map<std::string, std::vector<Json>>& telemetries) {
  auto controller = [&](const char* m) { return variants.at(m)["weights"]["controller"]; };
  const int64_t full_params = controller("ws-nerf")["network_parameters"];
  // no-fusion: one expert (E1 = D, weight 1), no texture mask: I_guide = D.
  EXPECT_EQ(controller("ws-nerf/no-fusion")["final_routing"], Json::array({1.0}));
  EXPECT_EQ(controller("ws-nerf")["final_routing"].size(), 3u);
  for (const Json& line : ControlLines(telemetries.at("ws-nerf/no-fusion"))) {
    EXPECT_FALSE(line.contains("ctrl_route_2") || line.contains("ctrl_mask_mean")) << line;
    EXPECT_EQ(line["ctrl_route_1"], 1.0) << line;
  }
  EXPECT_TRUE(StepLines(telemetries.at("ws-nerf/no-fusion"), "guide_mask_mean").empty());
  EXPECT_FALSE(StepLines(telemetries.at("ws-nerf"), "guide_mask_mean").empty());
  const std::vector<Json> full_controls = ControlLines(telemetries.at("ws-nerf"));
  ASSERT_GE(full_controls.size(), 2u);
  EXPECT_TRUE(full_controls.back().contains("ctrl_mask_mean") &&
              full_controls.back().contains("ctrl_route_3"));
  // no-world-state: no DINOv2, and the observer sees 2 numbers instead of 385 + 68, so the
  // controller has 451 x 64 fewer observer weights.
  EXPECT_EQ(variants.at("ws-nerf/no-world-state")["weights"]["dinov2"], "unused (no-world-state)");
  EXPECT_TRUE(variants.at("ws-nerf")["weights"]["dinov2"].is_object());
  EXPECT_EQ(full_params - controller("ws-nerf/no-world-state")["network_parameters"].get<int64_t>(),
            (385 + 68 - 2) * 64);
  // no-mamba: no Mamba block and no gate (H_t takes only the current observation: gate 1).
  EXPECT_LT(controller("ws-nerf/no-mamba")["network_parameters"].get<int64_t>(), full_params);
  for (const Json& line : ControlLines(telemetries.at("ws-nerf/no-mamba")))
    EXPECT_EQ(line["ctrl_gate_mean"], 1.0) << line;
  for (const Json& line : full_controls) {
    EXPECT_GT(line["ctrl_gate_mean"].get<double>(), 0.0) << line;
    EXPECT_LT(line["ctrl_gate_mean"].get<double>(), 1.0) << line;
  }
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
  // The guide loss (the only loss) falls: measured on this deterministic run (logged every 10
  // steps) 0.405 at step 10, 0.404 at 50 (the first cycle barely moves it: within 0.2%, no
  // check), 0.311 at 60 right after D is refreshed by Ng, 0.278 at 100. The checks take about
  // half of each measured fall: over the run (-31%) by 15%, over the second cycle (-11%) by 5%.
  double loss_10 = 0, loss_60 = 0, loss_100 = 0;
  for (const Json& line : ReadTelemetry(TelemetryPath(out))) {
    if (line.contains("event") || !line.contains("loss_guide")) continue;
    if (line["step"] == 10) loss_10 = line["loss_guide"];
    if (line["step"] == 60) loss_60 = line["loss_guide"];
    if (line["step"] == 100) loss_100 = line["loss_guide"];
  }
  EXPECT_GT(loss_10, 0.0);
  EXPECT_LT(loss_100, 0.85 * loss_10);
  EXPECT_LT(loss_100, 0.95 * loss_60);
  EXPECT_EQ(r["weights"]["guide"]["refreshes_done"], 1);  // 2 cycles: 1 boundary
  // The executors record names the very files that trained: their sha256.
  const Json& executors = r["weights"]["executors"];
  ASSERT_TRUE(executors.is_object()) << executors;
  EXPECT_EQ(executors.dump().find("random-init"), std::string::npos) << executors;
  for (const char* stage : {"n0", "ng"}) {
    const std::string sha = Sha256File(Data().executors + "/" + stage + ".safetensors");
    EXPECT_NE(executors.dump().find(sha), std::string::npos) << stage << ": " << executors;
  }
  // The refresh renders all 29 training views and runs Ng: hooks take real time, and less than
  // the whole run.
  EXPECT_GT(r["timings"]["hook_seconds"].get<double>(), 0.0);
  EXPECT_LT(r["timings"]["hook_seconds"].get<double>(), r["timings"]["train_seconds"].get<double>());
  std::printf("deepdeblurrf tiny: PSNR %.2f, train %.1f s (hooks %.1f s)\n",
              r["mean"]["psnr"].get<double>(), r["timings"]["train_seconds"].get<double>(),
              r["timings"]["hook_seconds"].get<double>());

  std::map<std::string, Json> variants;
  std::map<std::string, std::vector<Json>> telemetries;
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
    const std::vector<Json> telemetry = ReadTelemetry(TelemetryPath(dir));
    int control_lines = 0;
    for (const Json& line : telemetry) {
      if (line.value("event", "") == "control") {
        ++control_lines;
        EXPECT_TRUE(line.contains("ctrl_reward") && line.contains("ctrl_confidence")) << method;
      }
    }
    EXPECT_EQ(control_lines, 5) << method;
    telemetries[method] = telemetry;
    std::printf("%s tiny: PSNR %.2f, final C %.3f, train %.1f s (hooks %.1f s)\n", method,
                r["mean"]["psnr"].get<double>(), controller["final_confidence"].get<double>(),
                r["timings"]["train_seconds"].get<double>(),
                r["timings"]["hook_seconds"].get<double>());
  }
  CheckWhatEachAblationRemoves(variants, telemetries);
  // In every variant the guide term follows I_damp (measured for no-fusion: damping from control
  // step 40 of 100; the 600-step tiny matrix run asserts that damping starts, RegressE2eTest).
  for (const auto& [method, telemetry] : telemetries) {
    const testing::GuideDampingTrace trace = testing::CheckGuideFollowsDamping(telemetry);
    std::printf("%s tiny: guide on in %d log windows, off in %d, damping from step %lld\n",
                method.c_str(), trace.guided_windows, trace.damped_windows,
                static_cast<long long>(trace.damped_from));
  }

  // With scatter pixels beside the patches (the main job's sampler): both guided methods train,
  // every ray of a step is counted, and the guide loss stays finite where it covers them.
  const std::vector<std::string> scatter = {"iterations=30", "sampler.scatter_patches=48",
                                            "sampler.scatter_patch_size=1"};
  for (const char* method : {"deepdeblurrf", "ws-nerf"}) {
    const std::string dir = wsnerf::testing::MakeTempDir("guided_scatter");
    const Json r = Train(method, dir, scatter).results;
    const int rays_per_pixel = std::string(method) == "ws-nerf" ? 3 : 1;
    EXPECT_EQ(r["training"]["rays_per_iteration"], (2 * 16 * 16 + 48) * rays_per_pixel) << method;
    EXPECT_TRUE(std::isfinite(r["mean"]["psnr"].get<double>())) << method;
    const char* key = std::string(method) == "ws-nerf" ? "loss_guide_raw" : "loss_guide";
    const std::vector<Json> lines = StepLines(ReadTelemetry(TelemetryPath(dir)), key);
    ASSERT_FALSE(lines.empty()) << method;
    for (const Json& line : lines) EXPECT_TRUE(std::isfinite(line[key].get<double>())) << line;
  }
}

}  // namespace
}  // namespace wsnerf
