#include "networks/guide_targets.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/image_io.h"
#include "core/testing.h"
#include "engine/field/field.h"
#include "engine/trainer/telemetry.h"
#include "engine/trainer/trainer.h"
#include "engine/trainer/trainer_test_scene.h"

namespace wsnerf {
namespace {

TrainerOptions SmallOptions(int iterations) { return testing::SmallGuidedTrainerOptions(iterations); }

const Scene& BlurryScene() {
  static const Scene scene = testing::MakeSmallBlurryScene("guide_scene");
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

}  // namespace
}  // namespace wsnerf
