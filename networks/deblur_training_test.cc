#include "networks/deblur_training.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "core/error.h"
#include "core/sha256.h"
#include "core/testing.h"
#include "datasets/generator.h"
#include "engine/trainer/telemetry.h"

namespace wsnerf {
namespace {
namespace fs = std::filesystem;

TEST(DeblurTraining, PsnrLossIsMinusPsnr) {
  // MSE 0.01 and 1e-4: -20 and -40 dB, averaged over the batch; the 1e-8 inside the log adds
  // 2.2e-4 dB here.
  const at::Tensor gt = at::full({2, 3, 4, 5}, 0.4, at::kDouble);
  at::Tensor pred = gt.clone();
  pred[0] += 0.1;
  pred[1] += 0.01;
  const double expected = 10 / std::log(10.0) * (std::log(0.01 + 1e-8) + std::log(1e-4 + 1e-8)) / 2;
  EXPECT_NEAR(expected, -30.0, 3e-4);
  EXPECT_NEAR(PsnrLoss(pred, gt).item<double>(), expected, 1e-9);
}

TEST(DeblurTraining, ProxyRenderIsSeededAndBounded) {
  at::manual_seed(0);
  const at::Tensor sharp = at::rand({2, 3, 24, 32});
  ProxyRenderOptions o;
  const at::Tensor a = ProxyRender(sharp, o, 7);
  const at::Tensor b = ProxyRender(sharp, o, 7);
  const at::Tensor c = ProxyRender(sharp, o, 8);
  EXPECT_EQ(a.sizes(), sharp.sizes());
  EXPECT_TRUE(at::equal(a, b));
  EXPECT_FALSE(at::equal(a, c));
  EXPECT_GE(a.min().item<float>(), 0.0f);
  EXPECT_LE(a.max().item<float>(), 1.0f);
  // Every degradation off: the sharp image itself.
  ProxyRenderOptions off;
  off.blur_sigma_max = off.shift_max = off.warp_max = off.gain_max = off.noise_std_max = 0;
  EXPECT_TRUE(at::equal(ProxyRender(sharp, off, 7), sharp));
  // A pure shift of one pixel moves the content by one pixel (interior, bilinear exact).
  ProxyRenderOptions shift = off;
  shift.shift_max = 3.0;
  const at::Tensor ramp =
      at::arange(32, at::kFloat).div(32).view({1, 1, 1, 32}).expand({1, 3, 24, 32}).contiguous();
  const at::Tensor shifted = ProxyRender(ramp, shift, 3);
  // The ramp's slope is 1/32 per pixel: the shift in pixels is the mean difference * 32.
  const double dx = (shifted - ramp).slice(3, 4, 28).mean().item<double>() * 32;
  EXPECT_LE(std::abs(dx), 3.0 + 1e-4);
  EXPECT_GT(std::abs(dx), 1e-3);
}

TEST(DeblurTraining, OptionsPresetsAndJson) {
  for (const std::string& name : DeblurPresetNames()) {
    const DeblurTrainingOptions o = DeblurPreset(name);
    EXPECT_NO_THROW(o.Check()) << name;
    DeblurTrainingOptions back;
    ReadDeblurTrainingOptions(DeblurTrainingOptionsToJson(o), name, &back);
    EXPECT_EQ(DeblurTrainingOptionsToJson(back), DeblurTrainingOptionsToJson(o)) << name;
  }
  const DeblurTrainingOptions paper = DeblurPreset("paper");
  EXPECT_EQ(paper.n0.width, 32);
  EXPECT_EQ(paper.n0.encoder_blocks, (std::vector<int>{1, 1, 1, 28}));
  EXPECT_EQ(paper.ng.in_channels, 6);
  EXPECT_THROW(DeblurPreset("huge"), UserError);
  DeblurTrainingOptions o = DeblurPreset("tiny");
  EXPECT_THROW(ReadDeblurTrainingOptions(Json{{"n0_stpes", 3}}, "t", &o), UserError);
  o.crop_size = 40;  // not a multiple of 16
  EXPECT_THROW(o.Check(), UserError);
  o = DeblurPreset("tiny");
  EXPECT_THROW(ReadDeblurTrainingOptions(Json{{"render_input", "oracle"}}, "t", &o), UserError);
  EXPECT_EQ(ParseRenderInput(RenderInputName(RenderInput::kBootstrap)), RenderInput::kBootstrap);
  o = DeblurPreset("tiny");
  o.ng.in_channels = 3;
  EXPECT_THROW(o.Check(), UserError);
}

TEST(DeblurTraining, FindsTrainingScenesOfEverySplit) {
  const std::string dir = testing::MakeTempDir("deblur_find");
  EXPECT_THROW(FindDeblurTrainingScenes(dir), UserError);
  for (const char* s : {"motion/train/scene001", "motion/train/scene000", "defocus/train/scene000",
                        "motion/test/scene000"}) {
    fs::create_directories(fs::path(dir) / s / "blur");
    fs::create_directories(fs::path(dir) / s / "images_test");
  }
  fs::create_directories(fs::path(dir) / "real/test/scene000/blur");
  fs::create_directories(fs::path(dir) / "sb/train/scene000/blur");  // no images_test/
  EXPECT_EQ(FindDeblurTrainingScenes(dir),
            (std::vector<std::string>{"defocus/train/scene000", "motion/train/scene000",
                                      "motion/train/scene001"}));
  fs::remove_all(dir);
}

// One tiny motion training scene (128x96, 29 views), generated once for the cases below.
const std::string& TinyData() {
  static const std::string dir = [] {
    const std::string d = testing::MakeTempDir("deblur_data");
    GeneratorOptions g;
    g.preset = "tiny";
    g.splits = {BlurSplit::kMotion};
    g.test_scenes = 0;
    g.train_scenes = 1;
    g.out_dir = d;
    g.write_preview = false;
    g.progress = false;
    Generate(g);
    return d;
  }();
  return dir;
}

std::string Sha(const std::string& path) { return Sha256File(path); }

// Mechanics at a size that runs in seconds: results.json, no-op re-run, refusal of another
// config, a killed run that resumes to the same weights, LoadDeblurExecutors.
TEST(DeblurTraining, RunFolderResumeAndNoOp) {
  const std::string out = testing::MakeTempDir("deblur_run");
  TrainDeblurRequest request;
  request.data_dir = TinyData();
  request.out_dir = out + "/full";
  request.preset = "tiny";
  request.overrides = {"n0_steps=12",
                       "ng_steps=12",
                       "checkpoint_every=5",
                       "log_every=2",
                       "n0.width=4",
                       "ng.width=4",
                       "n0.encoder_blocks=[1,1]",
                       "n0.decoder_blocks=[1,1]",
                       "ng.encoder_blocks=[1,1]",
                       "ng.decoder_blocks=[1,1]",
                       "crop_size=32",
                       "batch_size=2"};
  const TrainDeblurOutcome full = TrainDeblur(request);
  ASSERT_TRUE(full.finished);
  EXPECT_FALSE(full.skipped);
  for (const char* f : {"config.json", "results.json", "telemetry.jsonl", "n0.safetensors",
                        "ng.safetensors", "checkpoints/n0.pt", "checkpoints/ng.pt", "log.txt"}) {
    EXPECT_TRUE(fs::exists(fs::path(request.out_dir) / f)) << f;
  }
  const Json& r = full.results;
  EXPECT_EQ(r["config_hash"], ReadJsonFile(request.out_dir + "/config.json")["config_hash"]);
  // 29 training views: positions 6, 13, 20, 27 are held out.
  EXPECT_EQ(r["sizes"]["validation_views"], 4);
  EXPECT_EQ(r["sizes"]["train_views"], 25);
  for (const char* k : {"blurry", "n0", "ng_proxy", "ng_blurry"}) {
    EXPECT_TRUE(r["validation"]["mean"][k].is_number()) << k;
  }
  EXPECT_EQ(r["validation"]["per_view"].size(), 4u);
  EXPECT_EQ(r["training"]["n0"]["steps"], 12);
  EXPECT_TRUE(r["environment"].contains("libtorch"));
  // Telemetry: one line per 2 steps of both stages, global step numbers.
  const std::vector<Json> lines = ReadTelemetry(request.out_dir + "/telemetry.jsonl");
  ASSERT_EQ(lines.size(), 12u);
  EXPECT_EQ(lines.back()["step"], 24);
  EXPECT_EQ(lines.back()["stage"], "ng");

  // Same config again: a no-op that returns the stored results.
  const TrainDeblurOutcome again = TrainDeblur(request);
  EXPECT_TRUE(again.skipped);
  EXPECT_EQ(again.results, full.results);
  // Another config in the same folder is refused (exit code 2 from the command).
  TrainDeblurRequest other = request;
  other.overrides.push_back("lr=5e-4");
  EXPECT_THROW(TrainDeblur(other), UserError);

  // A run killed after 8 steps (N0's last checkpoint at 5), resumed and killed again 13 steps
  // later (7 to finish N0, 6 of Ng whose last checkpoint is at 5), then resumed to the end,
  // gives bit-identical weights and the same results.
  TrainDeblurRequest killed = request;
  killed.out_dir = out + "/killed";
  killed.stop_after_steps = 8;
  EXPECT_FALSE(TrainDeblur(killed).finished);
  EXPECT_FALSE(fs::exists(killed.out_dir + "/results.json"));
  EXPECT_FALSE(fs::exists(killed.out_dir + "/n0.safetensors"));
  killed.stop_after_steps = 13;
  EXPECT_FALSE(TrainDeblur(killed).finished);
  EXPECT_TRUE(fs::exists(killed.out_dir + "/n0.safetensors"));
  EXPECT_FALSE(fs::exists(killed.out_dir + "/ng.safetensors"));
  EXPECT_THROW(LoadDeblurExecutors(killed.out_dir), UserError);
  killed.stop_after_steps = -1;
  const TrainDeblurOutcome resumed = TrainDeblur(killed);
  ASSERT_TRUE(resumed.finished);
  EXPECT_EQ(resumed.results["training"]["n0"]["resumed_from"], 12);
  EXPECT_EQ(resumed.results["training"]["ng"]["resumed_from"], 5);
  EXPECT_EQ(Sha(killed.out_dir + "/n0.safetensors"), Sha(request.out_dir + "/n0.safetensors"));
  EXPECT_EQ(Sha(killed.out_dir + "/ng.safetensors"), Sha(request.out_dir + "/ng.safetensors"));
  EXPECT_EQ(resumed.results["validation"]["mean"], full.results["validation"]["mean"]);
  const std::vector<Json> resumed_lines = ReadTelemetry(killed.out_dir + "/telemetry.jsonl");
  ASSERT_EQ(resumed_lines.size(), lines.size());
  for (size_t i = 0; i < lines.size(); ++i) {
    EXPECT_EQ(resumed_lines[i]["step"], lines[i]["step"]);
    EXPECT_EQ(resumed_lines[i]["loss"], lines[i]["loss"]) << i;
  }

  // The executors load back with the recorded hashes and reproduce the validation numbers.
  DeblurExecutors executors = LoadDeblurExecutors(request.out_dir);
  EXPECT_EQ(executors.record["config_hash"], r["config_hash"]);
  EXPECT_EQ(executors.record["n0"]["sha256"], Sha(request.out_dir + "/n0.safetensors"));
  EXPECT_EQ(executors.record["ng"]["sha256"], Sha(request.out_dir + "/ng.safetensors"));
  EXPECT_EQ(executors.n0->options().in_channels, 3);
  EXPECT_EQ(executors.ng->options().in_channels, 6);
  EXPECT_THROW(LoadDeblurExecutors(out + "/nothing"), UserError);

  // --overwrite discards the other config's folder and trains afresh.
  other.overwrite = true;
  other.overrides = request.overrides;
  other.overrides[0] = "n0_steps=4";
  other.overrides[1] = "ng_steps=4";
  const TrainDeblurOutcome replaced = TrainDeblur(other);
  EXPECT_TRUE(replaced.finished);
  EXPECT_EQ(replaced.results["training"]["n0"]["steps"], 4);
  EXPECT_EQ(replaced.results["training"]["n0"]["resumed_from"], -1);
  fs::remove_all(out);
}

}  // namespace
}  // namespace wsnerf
