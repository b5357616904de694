#include "ws_nerf/guide_targets.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/image_io.h"
#include "core/testing.h"
#include "ws_nerf/deepdeblurrf_hooks.h"
#include "ws_nerf/field.h"
#include "ws_nerf/telemetry.h"
#include "ws_nerf/trainer.h"
#include "ws_nerf/trainer_test_scene.h"

namespace wsnerf {
namespace {

TrainerOptions SmallOptions(int iterations) {
  TrainerOptions o;
  o.iterations = iterations;
  o.sampler.patch_size = 16;  // the guide loss's 11x11 SSIM window needs >= 11
  o.sampler.num_patches = 2;
  o.field.encoding.num_levels = 6;
  o.field.encoding.log2_table_size = 12;
  o.field.encoding.max_resolution = 128;
  o.field.density_hidden_width = 32;
  o.field.color_hidden_width = 32;
  o.render.max_samples_per_ray = 16;
  o.occupancy.resolution = 16;
  o.probe_every = 0;
  o.checkpoint_every = 5;
  o.log_every = 5;
  o.progress_interval_s = 1e9;
  return o;
}

const Scene& BlurryScene() {
  static const Scene scene = [] {
    testing::PlaneSceneOptions options;
    options.width = 32;
    options.height = 24;
    options.blur_angle = 0.05;
    return testing::MakePlaneScene(wsnerf::testing::MakeTempDir("guide_scene"), options);
  }();
  return scene;
}

// Stand-ins for N0 and Ng with hand-checkable outputs.
at::Tensor HalfOf(const at::Tensor& b) { return 0.5 * b; }
at::Tensor MeanOf(const at::Tensor& b, const at::Tensor& s) { return 0.5 * (b + s); }

TEST(GuideCycles, BoundariesFollowTheOfficialCycleLengths) {
  GuideCycleOptions o;  // 5 cycles, 1:1:1:1:2 as DeepDeblurRF's 10k,10k,10k,10k,20k
  EXPECT_EQ(CycleBoundaries(o, 600), (std::vector<int64_t>{100, 200, 300, 400}));
  EXPECT_EQ(BoundaryPeriod(CycleBoundaries(o, 600)), 100);
  EXPECT_EQ(BoundaryPeriod(CycleBoundaries(o, 300)), 50);
  o.cycles = 1;
  o.cycle_weights = {1};
  EXPECT_TRUE(CycleBoundaries(o, 600).empty());
  EXPECT_EQ(BoundaryPeriod({}), 0);
  o.cycles = 3;
  EXPECT_THROW(o.Check(), UserError);  // weights do not match the cycle count
  o.cycle_weights = {1, 0, 1};
  EXPECT_THROW(o.Check(), UserError);
}

TEST(GuideTargets, InitialRefreshPatchesAndState) {
  Trainer trainer(BlurryScene(), SmallOptions(4), 1, "");
  GuideTargets targets(HalfOf, MeanOf);
  targets.Initialize(trainer);
  ASSERT_EQ(targets.num_slots(), static_cast<int>(trainer.train_views().size()));
  EXPECT_TRUE(at::allclose(targets.Image(1), 0.5 * trainer.BlurryImage(1)));
  const double change = targets.Refresh(trainer);
  const at::Tensor render = ToSrgb(trainer.RenderTrainCrop(1)).data;
  EXPECT_TRUE(at::allclose(targets.Image(1), 0.5 * (trainer.BlurryImage(1) + render), 1e-5, 1e-6));
  EXPECT_GT(change, 0.0);
  EXPECT_EQ(targets.refreshes(), 1);

  PatchBatch batch;
  batch.patch_size = 4;
  batch.slots = {1, 0};
  batch.x0 = {3, 0};
  batch.y0 = {2, 5};
  at::Tensor patches = targets.Patches(batch);
  ASSERT_EQ(patches.sizes(), (at::IntArrayRef{2, 4, 4, 3}));
  EXPECT_TRUE(at::equal(patches[0], targets.Image(1).slice(0, 2, 6).slice(1, 3, 7)));
  EXPECT_TRUE(at::equal(patches[1], targets.Image(0).slice(0, 5, 9).slice(1, 0, 4)));

  std::map<std::string, at::Tensor> state;
  targets.AppendState("g.", &state);
  GuideTargets restored(HalfOf, MeanOf);
  restored.LoadState("g.", state, targets.num_slots());
  EXPECT_EQ(restored.refreshes(), 1);
  EXPECT_TRUE(at::equal(restored.Image(2), targets.Image(2)));
  restored.Initialize(trainer);  // restored images are kept, not recomputed
  EXPECT_TRUE(at::equal(restored.Image(2), targets.Image(2)));
  state.erase("g.d.1");
  EXPECT_THROW(restored.LoadState("g.", state, targets.num_slots()), UserError);
}

// Stops the run at `kill_at` as a killed process would (after the checkpoint of an earlier step).
class KilledDeepDeblurRfHooks : public DeepDeblurRfHooks {
 public:
  using DeepDeblurRfHooks::DeepDeblurRfHooks;
  int64_t kill_at = -1;
  std::vector<Schedule> Schedules() const override {
    std::vector<Schedule> s = DeepDeblurRfHooks::Schedules();
    s.push_back({"kill", kill_at});
    return s;
  }
  std::map<std::string, double> OnSchedule(const std::string& name, int64_t step,
                                           TrainerAccess& trainer) override {
    if (name == "kill") throw std::runtime_error("simulated kill");
    return DeepDeblurRfHooks::OnSchedule(name, step, trainer);
  }
};

TEST(DeepDeblurRfHooks, GuideOnlyTrainingRefreshesAtBoundariesAndResumes) {
  DeepDeblurRfOptions options;
  options.cycles.cycles = 3;
  options.cycles.cycle_weights = {1, 1, 2};  // 12 steps: refresh after 3 and 6
  const std::string dir = wsnerf::testing::MakeTempDir("ddrf_hooks");
  auto make = [&] {
    return std::make_shared<DeepDeblurRfHooks>(
        options, std::make_unique<GuideTargets>(HalfOf, MeanOf), Json{{"n0", "test"}});
  };
  TrainerOptions trainer_options = SmallOptions(12);
  {
    // Killed at step 7, between the two refreshes; the last checkpoint is step 5's.
    auto killed = std::make_shared<KilledDeepDeblurRfHooks>(
        options, std::make_unique<GuideTargets>(HalfOf, MeanOf), Json{{"n0", "test"}});
    killed->kill_at = 7;
    Trainer t(BlurryScene(), trainer_options, 2, dir, killed);
    EXPECT_THROW(t.Train(), std::runtime_error);
  }
  auto hooks = make();
  Trainer trainer(BlurryScene(), trainer_options, 2, dir, hooks);
  TrainSummary summary = trainer.Train();
  EXPECT_EQ(summary.resumed_from, 5);
  const Json record = hooks->ResultsRecord();
  EXPECT_EQ(record.at("guide").at("refresh_steps"), (Json{3, 6}));
  EXPECT_EQ(record.at("guide").at("cycles").at("cycles"), 3);
  // Refreshed at 3 before the kill, restored from step 5's checkpoint, refreshed at 6.
  EXPECT_EQ(record.at("guide").at("refreshes_done"), 2);
  std::vector<int64_t> refresh_steps;
  bool guide_logged = false, recon_weighted = false;
  for (const Json& r : ReadTelemetry(TelemetryPath(dir))) {
    if (r.value("event", "") == "refresh") refresh_steps.push_back(r.at("step"));
    if (r.contains("loss_guide")) guide_logged = true;
    // The total loss is the guide loss alone: the reconstruction term has weight 0.
    if (r.contains("loss_guide") && r.contains("loss") &&
        std::abs(r.at("loss").get<double>() - r.at("loss_guide").get<double>()) > 1e-9) {
      recon_weighted = true;
    }
  }
  EXPECT_EQ(refresh_steps, (std::vector<int64_t>{3, 6}));
  EXPECT_TRUE(guide_logged);
  EXPECT_FALSE(recon_weighted);
}

TEST(DeepDeblurRfHooks, RestartReinitialisesTheFieldAtEachBoundary) {
  auto run = [](bool restart) {
    DeepDeblurRfOptions options;
    options.cycles.cycles = 2;
    options.cycles.cycle_weights = {1, 1};
    options.cycles.restart_field = restart;
    auto hooks = std::make_shared<DeepDeblurRfHooks>(
        options, std::make_unique<GuideTargets>(HalfOf, MeanOf), Json::object());
    Trainer trainer(BlurryScene(), SmallOptions(4), 3, "", hooks);
    trainer.Train();
    return trainer.field().parameters()[0].detach().clone();
  };
  // The restart at step 2 is the only difference between the two runs.
  EXPECT_FALSE(at::equal(run(true), run(false)));
  EXPECT_TRUE(at::equal(run(false), run(false)));
  EXPECT_THROW(ReadDeepDeblurRfOptions(Json{{"cycles", {{"cycles", 0}}}}, "test"), UserError);
  EXPECT_THROW(ReadDeepDeblurRfOptions(Json{{"cycles", {{"cycle_weigths", Json::array()}}}}, "test"),
               UserError);
  const DeepDeblurRfOptions two =
      ReadDeepDeblurRfOptions(Json{{"cycles", {{"cycles", 2}, {"cycle_weights", {1, 3}}}}}, "test");
  EXPECT_EQ(CycleBoundaries(two.cycles, 100), (std::vector<int64_t>{25}));
}

}  // namespace
}  // namespace wsnerf
