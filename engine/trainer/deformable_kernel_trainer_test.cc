// The deformable sparse kernel (Deblur-NeRF) inside the trainer: its options in the trainer's
// JSON, and a small run that learns, resumes bit-identically and renders test views without it.
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/testing.h"
#include "engine/blur/deformable_kernel.h"
#include "engine/trainer/train_options.h"
#include "engine/trainer/trainer.h"
#include "engine/trainer/trainer_test_scene.h"

namespace wsnerf {
namespace {

TEST(DeformableKernelTrainer, OptionsExcludeTheTrajectoryModelAndRoundTrip) {
  // Trainer options: the two blur models exclude each other; bad kernel options and names are
  // rejected; the JSON form round-trips.
  TrainerOptions t;
  t.blur_kernel = BlurKernel::kDeformableSparse;
  EXPECT_NO_THROW(t.Check());
  EXPECT_EQ(t.RaysPerPixel(), 5);
  t.blur_model = true;
  EXPECT_THROW(t.Check(), UserError);
  t.blur_model = false;
  t.kernel.num_points = 0;
  EXPECT_THROW(t.Check(), UserError);
  t.kernel.num_points = 3;
  t.lr_kernel_init = 0;
  EXPECT_THROW(t.Check(), UserError);
  t.lr_kernel_init = 1e-3;
  t.kernel.anchor_first_point = false;
  Json json = TrainerOptionsToJson(t);
  EXPECT_EQ(json["blur_kernel"], "dsk");
  TrainerOptions back;
  ReadTrainerOptions(json, "test", &back);
  EXPECT_EQ(TrainerOptionsToJson(back), json);
  EXPECT_EQ(back.RaysPerPixel(), 3);
  Json bad = json;
  bad["blur_kernel"] = "deformable";
  EXPECT_THROW(ReadTrainerOptions(bad, "test", &back), UserError);
  bad = json;
  bad["kernel"]["num_pts"] = 5;
  EXPECT_THROW(ReadTrainerOptions(bad, "test", &back), UserError);
}

TrainerOptions SmallKernelTrainer() {
  TrainerOptions o = testing::SmallTrainerOptions();
  o.sampler.num_patches = 2;
  o.blur_kernel = BlurKernel::kDeformableSparse;
  o.kernel.num_points = 3;
  o.kernel.start_fraction = 0.25;  // steps 0, 1 plain, the kernel from step 2
  o.lr_kernel_init = 1e-2;
  return o;
}

const Scene& KernelScene() {
  static const Scene scene = [] {
    testing::PlaneSceneOptions options;
    options.width = 32;
    options.height = 24;
    options.blur_angle = 0.05;
    return testing::MakePlaneScene(wsnerf::testing::MakeTempDir("kernel_scene"), options);
  }();
  return scene;
}

std::vector<at::Tensor> KernelParameters(const Trainer& trainer) {
  std::vector<at::Tensor> out;
  for (const auto& p : trainer.kernel()->parameters()) out.push_back(p.detach().clone());
  return out;
}

TEST(DeformableKernelTrainer, LearnsResumesAndRendersTestViewsWithoutTheKernel) {
  TrainerOptions options = SmallKernelTrainer();
  const std::string a = wsnerf::testing::MakeTempDir("kernel_resume_a");
  const std::string b = wsnerf::testing::MakeTempDir("kernel_resume_b");
  Trainer straight(KernelScene(), options, 21, a);
  ASSERT_NE(straight.kernel(), nullptr);
  EXPECT_FALSE(straight.KernelActiveAt(1));
  EXPECT_TRUE(straight.KernelActiveAt(2));
  const std::vector<at::Tensor> initial = KernelParameters(straight);
  straight.Train();
  const std::vector<at::Tensor> trained = KernelParameters(straight);
  bool changed = false;
  for (size_t i = 0; i < initial.size(); ++i) changed |= !at::equal(initial[i], trained[i]);
  EXPECT_TRUE(changed);
  EXPECT_EQ(straight.rays_rendered(), 2 * 128 + 6 * 128 * 3);  // 2 plain steps, 6 with K = 3
  EXPECT_TRUE(straight.last_telemetry().contains("lr_kernel"));
  EXPECT_TRUE(straight.last_telemetry().contains("kernel_weight_ref"));
  {
    Trainer first(KernelScene(), options, 21, b);
    for (int i = 0; i < 4; ++i) first.Step();
    first.SaveCheckpointTo(CheckpointPath(b));
  }
  Trainer resumed(KernelScene(), options, 21, b);
  resumed.Train();
  const std::vector<at::Tensor> again = KernelParameters(resumed);
  for (size_t i = 0; i < trained.size(); ++i) EXPECT_TRUE(at::equal(trained[i], again[i])) << i;
  // A training view's sharp estimate is the plain ray's render: the same as rendering the view
  // as a test view at its pose.
  const int slot = 0;
  const int view = straight.train_views()[slot];
  EXPECT_TRUE(at::allclose(straight.RenderTrainCrop(slot).data, straight.RenderViewCrop(view).data,
                           1e-5, 1e-5));
}

}  // namespace
}  // namespace wsnerf
