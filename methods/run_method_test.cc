#include "methods/run_method.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/error.h"
#include "core/sha256.h"
#include "core/testing.h"
#include "datasets/scene_io.h"
#include "engine/field/mixed_precision.h"
#include "engine/trainer/train_presets.h"
#include "engine/trainer/trainer.h"
#include "engine/trainer/trainer_test_scene.h"
#include "methods/method_registry.h"

namespace wsnerf {
namespace {
namespace fs = std::filesystem;

// A readable scene folder (LLFF layout + images_test/) of the analytic plane.
std::string PlaneSceneDir(const std::string& name, double blur) {
  const std::string dir = wsnerf::testing::MakeTempDir(name) + "/planes/" + name;
  testing::PlaneSceneOptions options;
  options.width = 32;
  options.height = 24;
  options.blur_angle = blur;
  Scene scene = testing::MakePlaneScene(dir, options);
  WriteScenePoseFiles(dir, scene);
  return dir;
}

RunRequest SmallRequest(const std::string& scene, const std::string& out) {
  RunRequest request;
  request.method = "nerf";
  request.scene_dir = scene;
  request.out_dir = out;
  request.preset = "tiny";
  request.overrides = {"iterations=6", "checkpoint_every=3", "probe_every=3",
                       "sampler.num_patches=2", "field.encoding.log2_table_size=12"};
  return request;
}

TEST(MethodRegistry, KnownMethodsAndErrors) {
  for (const char* name : {"nerf", "bad-nerf", "sharp-oracle"}) EXPECT_EQ(FindMethod(name).name, name);
  try {
    FindMethod("ws-nerf-x");
    FAIL();
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("bad-nerf"), std::string::npos);
  }
  EXPECT_THROW(TrainPreset("huge"), UserError);
  for (const std::string& preset : TrainPresetNames()) {
    TrainerOptions options;
    ReadTrainerOptions(TrainPreset(preset), preset, &options);  // presets use only known keys
    EXPECT_NO_THROW(options.Check()) << preset;
  }
}

TEST(RunConfig, MethodsPresetsAndOverridesResolve) {
  const std::string scene = PlaneSceneDir("config_scene", 0.0);
  RunRequest request = SmallRequest(scene, "/tmp/unused");
  Json nerf = ResolveRunConfig(request);
  EXPECT_EQ(nerf["trainer"]["iterations"], 6);
  EXPECT_EQ(nerf["trainer"]["blur_model"], false);
  EXPECT_EQ(nerf["scene"], "config_scene");
  EXPECT_EQ(nerf["dataset"], "planes");
  request.method = "bad-nerf";
  Json bad = ResolveRunConfig(request);
  EXPECT_EQ(bad["trainer"]["blur_model"], true);
  EXPECT_EQ(bad["trainer"]["trajectory"]["num_virtual_cameras"], 5);  // tiny preset
  request.overrides.push_back("trainer.trajectory.num_virtual_cameras=3");
  EXPECT_EQ(ResolveRunConfig(request)["trainer"]["trajectory"]["num_virtual_cameras"], 3);
  request.method = "deblur-nerf";
  Json deblur = ResolveRunConfig(request);
  EXPECT_EQ(deblur["trainer"]["blur_model"], false);
  EXPECT_EQ(deblur["trainer"]["blur_kernel"], "dsk");
  EXPECT_EQ(deblur["trainer"]["kernel"]["num_points"], 5);
  request.overrides.push_back("trainer.kernel.num_points=3");
  EXPECT_EQ(ResolveRunConfig(request)["trainer"]["kernel"]["num_points"], 3);
  request.overrides.push_back("trainer.blur_model=true");  // two blur models: rejected
  EXPECT_THROW(ResolveRunConfig(request), UserError);
  request.overrides.resize(request.overrides.size() - 2);
  request.method = "sharp-oracle";
  EXPECT_EQ(ResolveRunConfig(request)["trainer"]["training_images"], "sharp");
  // Hash: stable, and sensitive to every setting.
  EXPECT_EQ(ConfigHash(nerf), ConfigHash(ResolveRunConfig(SmallRequest(scene, "/tmp/unused"))));
  EXPECT_NE(ConfigHash(nerf), ConfigHash(bad));
  RunRequest seeded = SmallRequest(scene, "/tmp/unused");
  seeded.seed = 1;
  EXPECT_NE(ConfigHash(nerf), ConfigHash(ResolveRunConfig(seeded)));
  // "auto" precision is resolved into the config, so the hash says which precision trained.
  EXPECT_EQ(nerf.at("trainer").at("precision"), "auto");
  EXPECT_EQ(nerf.at("precision_resolved"), PrecisionName(ResolvePrecision("auto")));
  for (const char* precision : {"fp32", "bf16"}) {
    RunRequest pinned = SmallRequest(scene, "/tmp/unused");
    pinned.overrides = {std::string("precision=") + precision};
    const Json config = ResolveRunConfig(pinned);
    EXPECT_EQ(config.at("precision_resolved"), precision);
    // The same precision as auto resolves to: the trainer sections differ ("auto" vs the name),
    // but the resolved precision agrees; the other one differs in the resolved precision too.
    if (nerf.at("precision_resolved") != precision) {
      EXPECT_NE(ConfigHash(config), ConfigHash(nerf));
    }
  }
  // Bad overrides name the key.
  RunRequest typo = SmallRequest(scene, "/tmp/unused");
  typo.overrides = {"iteratoins=5"};
  EXPECT_THROW(ResolveRunConfig(typo), UserError);
  typo.overrides = {"iterations=-1"};
  EXPECT_THROW(ResolveRunConfig(typo), UserError);
  typo.overrides = {"sampler.patch_size=oops"};
  EXPECT_THROW(ResolveRunConfig(typo), UserError);
  typo = SmallRequest(scene, "/tmp/unused");
  typo.method = "no-such-method";
  EXPECT_THROW(ResolveRunConfig(typo), UserError);
}

// Evaluation settings appear in a config only when set, carry the model's sha256 (a refitted
// model re-evaluates), and are checked with the key named.
TEST(RunConfig, EvaluationSettingsAreOptionalCheckedAndHashed) {
  const std::string scene = PlaneSceneDir("eval_config_scene", 0.0);
  const Json plain = ResolveRunConfig(SmallRequest(scene, "/tmp/unused"));
  EXPECT_FALSE(plain.contains("evaluation"));
  const std::string model = testing::MakeTempDir("eval_config_model") + "/model.json";
  WriteJsonFile(model, Json{{"info", {{"block_size", 32}}}});
  RunRequest set = SmallRequest(scene, "/tmp/unused");
  set.overrides = {"evaluation.niqe_model=" + model, "evaluation.niqe_block_size=32"};
  const Json scored = ResolveRunConfig(set);
  ASSERT_TRUE(scored.contains("evaluation"));
  EXPECT_EQ(scored["evaluation"]["niqe_block_size"], 32);
  EXPECT_EQ(scored["evaluation"]["niqe_model_sha256"], Sha256File(model));
  EXPECT_NE(ConfigHash(scored), ConfigHash(plain));
  WriteJsonFile(model, Json{{"info", {{"block_size", 32}, {"refit", true}}}});
  EXPECT_NE(ConfigHash(ResolveRunConfig(set)), ConfigHash(scored));
  for (const std::vector<std::string>& bad :
       {std::vector<std::string>{"evaluation.niqe_block_size=7"},
        std::vector<std::string>{"evaluation.niqe_model=/no/such/model.json"},
        std::vector<std::string>{"evaluation.niqe_blocks=32"}}) {
    RunRequest r = SmallRequest(scene, "/tmp/unused");
    r.overrides = bad;
    try {
      ResolveRunConfig(r);
      ADD_FAILURE() << bad[0] << " was accepted";
    } catch (const UserError& e) {
      EXPECT_NE(std::string(e.what()).find("evaluation.niqe_"), std::string::npos) << e.what();
    }
  }
}

// The guided methods' config.json holds every option their hooks read, defaults included: a
// default that changes then changes the config hash, so a folder trained under the old default
// is not taken as done. Setting an option to its default is the same config; another value is
// not; an unknown key is refused when the config is resolved, before anything trains.
TEST(RunConfig, GuidedMethodsWriteEveryOptionWithItsDefault) {
  const std::string scene = PlaneSceneDir("options_config_scene", 0.0);
  for (const char* method : {"ws-nerf", "ws-nerf/no-mamba", "deepdeblurrf"}) {
    RunRequest request = SmallRequest(scene, "/tmp/unused");
    request.method = method;
    const Json plain = ResolveRunConfig(request);
    const Json& options = plain.at("method_options");
    EXPECT_EQ(options.at("executors"), "") << method;
    ASSERT_TRUE(options.contains("cycles")) << method << ": " << options.dump();
    const double cycle_weight = options.at("cycles").at("cycle_weights").at(0).get<double>();
    RunRequest same = request;
    same.overrides.push_back("method_options.cycles.cycle_weights=[" +
                             std::to_string(cycle_weight) + ",1,1,1,2]");
    RunRequest other = request;
    other.overrides.push_back("method_options.cycles.cycle_weights=[3,1,1,1,2]");
    EXPECT_EQ(ConfigHash(ResolveRunConfig(same)), ConfigHash(plain)) << method;
    EXPECT_NE(ConfigHash(ResolveRunConfig(other)), ConfigHash(plain)) << method;
    RunRequest typo = request;
    typo.overrides.push_back("method_options.cycels=3");
    EXPECT_THROW(ResolveRunConfig(typo), UserError) << method;
  }
  RunRequest ws = SmallRequest(scene, "/tmp/unused");
  ws.method = "ws-nerf/no-fusion";
  const Json resolved = ResolveRunConfig(ws).at("method_options");
  EXPECT_EQ(resolved.at("variant"), "no-fusion");
  EXPECT_EQ(resolved.at("reward_crop"), 1.0);
  EXPECT_EQ(resolved.at("defer_refresh_while_damped"), true);
}

TEST(RunMethod, WritesResultsLastAndSkipsDoneRuns) {
  const std::string scene = PlaneSceneDir("results_scene", 0.0);
  const std::string out = wsnerf::testing::MakeTempDir("results_run");
  RunRequest request = SmallRequest(scene, out);
  RunOutcome first = RunMethod(request);
  EXPECT_FALSE(first.skipped);
  const Json& r = first.results;
  for (const char* key : {"method", "dataset", "scene", "seed", "config_hash", "protocol", "mean",
                          "per_image", "weights", "timings", "environment", "sha256", "training"}) {
    EXPECT_TRUE(r.contains(key)) << key;
  }
  EXPECT_EQ(r["method"], "nerf");
  EXPECT_EQ(r["protocol"], "blurrf");
  EXPECT_EQ(r["config_hash"], ConfigHash(ResolveRunConfig(request)));
  // Test views 0, 4, 8 of the 9-view scene.
  EXPECT_EQ(r["per_image"].size(), 3u);
  EXPECT_TRUE(r["per_image"].contains("004"));
  EXPECT_TRUE(r["mean"]["psnr"].is_number());
  EXPECT_TRUE(r["mean"]["ssim_deblurnerf"].is_number());
  EXPECT_TRUE(r["mean"].contains("lpips_alex"));
  EXPECT_GT(r["timings"]["train_seconds"].get<double>(), 0.0);
  EXPECT_GT(r["timings"]["rays_per_second"].get<double>(), 0.0);
  EXPECT_GT(r["timings"]["peak_memory_bytes"].get<double>(), 1e6);
  EXPECT_TRUE(r["environment"].contains("threads"));
  EXPECT_EQ(r["training"]["iterations"], 6);
  EXPECT_EQ(r["weights"]["controller"], "none");
  for (const char* view : {"000", "004", "008"}) {
    const std::string png = out + "/renders/test/" + std::string(view) + ".png";
    ASSERT_TRUE(fs::exists(png)) << png;
    EXPECT_EQ(r["sha256"]["renders"][view], Sha256File(png));
    EXPECT_EQ(r["sha256"]["gt"][view], Sha256File(scene + "/images/" + std::string(view) + ".png"));
  }
  EXPECT_TRUE(fs::exists(out + "/config.json"));
  EXPECT_TRUE(fs::exists(out + "/telemetry.jsonl"));
  EXPECT_TRUE(fs::exists(out + "/log.txt"));
  EXPECT_TRUE(fs::exists(CheckpointPath(out)));
  EXPECT_TRUE(RunIsDone(out, first.results["config_hash"]));

  // Same config: skipped, nothing rewritten.
  const auto stamp = fs::last_write_time(out + "/results.json");
  RunOutcome again = RunMethod(request);
  EXPECT_TRUE(again.skipped);
  EXPECT_EQ(fs::last_write_time(out + "/results.json"), stamp);
  // Another config in the same folder is refused unless --overwrite.
  RunRequest other = request;
  other.overrides.push_back("iterations=4");
  EXPECT_FALSE(RunIsDone(out, ConfigHash(ResolveRunConfig(other))));
  EXPECT_THROW(RunMethod(other), UserError);
  other.overwrite = true;
  RunOutcome redone = RunMethod(other);
  EXPECT_FALSE(redone.skipped);
  EXPECT_EQ(redone.results["training"]["iterations"], 4);
  // --supersede (what the runner passes): the run of another config moves into
  // superseded/<its hash>/ with its checkpoint, and the new one is trained.
  RunRequest third = request;
  third.overrides.push_back("iterations=3");
  third.supersede = true;
  RunOutcome replaced = RunMethod(third);
  EXPECT_EQ(replaced.results["training"]["iterations"], 3);
  const std::string kept =
      out + "/superseded/" + redone.results["config_hash"].get<std::string>().substr(0, 12);
  ASSERT_TRUE(fs::exists(kept + "/results.json"));
  EXPECT_EQ(ReadJsonFile(kept + "/results.json")["training"]["iterations"], 4);
  EXPECT_TRUE(fs::exists(CheckpointPath(kept)));
  EXPECT_TRUE(RunIsDone(out, replaced.results["config_hash"]));
  // A results.json with a wrong hash does not count as done.
  Json tampered = ReadJsonFile(out + "/results.json");
  tampered["config_hash"] = "0";
  WriteJsonFile(out + "/results.json", tampered);
  EXPECT_FALSE(RunIsDone(out, replaced.results["config_hash"]));

  // wsnerf render: the train split renders sharp estimates of the training views.
  std::vector<std::string> written = RenderRun(out, "train", out + "/train_renders");
  EXPECT_EQ(written.size(), 6u);
  for (const std::string& path : written) EXPECT_TRUE(fs::exists(path));
  EXPECT_THROW(RenderRun(out, "val", ""), UserError);
  EXPECT_THROW(RenderRun(scene, "test", ""), UserError);  // not a run directory
}

TEST(RunMethod, SharpOracleRefusesScenesWithoutTrainingGt) {
  const std::string scene = PlaneSceneDir("nogt_scene", 0.0);
  fs::remove_all(scene + "/images_test");
  RunRequest request = SmallRequest(scene, wsnerf::testing::MakeTempDir("nogt_run"));
  request.method = "sharp-oracle";
  try {
    RunMethod(request);
    FAIL() << "no error";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("images_test"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace wsnerf
