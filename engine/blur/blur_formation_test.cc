#include "engine/blur/blur_formation.h"

#include <gtest/gtest.h>

#include "engine/field/field.h"
#include "engine/field/renderer.h"
#include "engine/trainer/trainer.h"

namespace wsnerf {
namespace {

Camera TestCamera(double x) {
  Camera c;
  c.width = 20;
  c.height = 10;
  c.fx = c.fy = 18;
  c.cx = 10;
  c.cy = 5;
  c.world_from_camera.block<3, 3>(0, 0) =
      Eigen::AngleAxisd(0.2, Eigen::Vector3d(0, 1, 0)).toRotationMatrix();
  c.world_from_camera.block<3, 1>(0, 3) = Eigen::Vector3d(x, 0.1, -0.2);
  return c;
}

PatchBatch TestBatch() {
  PatchBatch batch;
  batch.patch_size = 2;
  batch.slots = {1, 0};
  batch.x0 = {3, 10};
  batch.y0 = {1, 5};
  batch.pixels = at::cat({PatchPixels(3, 1, 2, 2), PatchPixels(10, 5, 2, 2)}, 0);
  batch.targets = at::zeros({2, 2, 2, 3});
  return batch;
}

TEST(BlurFormation, BaseRaysMatchCameraRays) {
  TrainingCameras cameras({TestCamera(0.0), TestCamera(0.5)});
  PatchBatch batch = TestBatch();
  Rays rays = MakeBatchRays(batch, cameras, nullptr);
  ASSERT_EQ(rays.Size(), 8);
  Rays expected = CameraRays(cameras.camera(1), cameras.camera(1).world_from_camera,
                             batch.pixels.narrow(0, 0, 4));
  EXPECT_TRUE(at::allclose(rays.origins.narrow(0, 0, 4), expected.origins, 1e-6, 1e-6));
  EXPECT_TRUE(at::allclose(rays.directions.narrow(0, 0, 4), expected.directions, 1e-6, 1e-6));
  // Same direction as core's ray generation (which may normalize).
  Rays core = GenerateRays(cameras.camera(1), batch.pixels.narrow(0, 0, 4));
  at::Tensor ours = expected.directions / expected.directions.norm(2, 1, true);
  at::Tensor theirs = core.directions / core.directions.norm(2, 1, true);
  EXPECT_TRUE(at::allclose(ours, theirs, 1e-5, 1e-5));
  EXPECT_TRUE(at::allclose(expected.origins, core.origins, 1e-5, 1e-5));
}

TEST(BlurFormation, ZeroOffsetsGiveTheBaseRayForEveryVirtualCamera) {
  TrainingCameras cameras({TestCamera(0.0), TestCamera(0.5)});
  TrajectoryOptions options;
  options.initial_noise = 0.0;
  options.num_virtual_cameras = 5;
  CameraTrajectories trajectories(2, options, 3);
  PatchBatch batch = TestBatch();
  Rays base = MakeBatchRays(batch, cameras, nullptr);
  Rays virt = MakeBatchRays(batch, cameras, &trajectories);
  ASSERT_EQ(virt.Size(), 40);
  for (int k = 0; k < 5; ++k) {
    at::Tensor o = SelectVirtualCamera(virt.origins, 5, k);
    at::Tensor d = SelectVirtualCamera(virt.directions, 5, k);
    EXPECT_TRUE(at::allclose(o, base.origins, 1e-6, 1e-6)) << k;
    EXPECT_TRUE(at::allclose(d, base.directions, 1e-6, 1e-6)) << k;
  }
}

TEST(BlurFormation, ZeroOffsetBlurEqualsSharpRenderAndGradientsReachOffsets) {
  at::manual_seed(0);
  FieldOptions field_options;
  field_options.encoding.num_levels = 4;
  field_options.encoding.log2_table_size = 12;
  field_options.encoding.init_scale = 0.5;  // a non-trivial random field
  RadianceField field(field_options);
  TrainingCameras cameras({TestCamera(0.0), TestCamera(0.5)});
  TrajectoryOptions options;
  options.initial_noise = 0.0;
  options.num_virtual_cameras = 7;
  CameraTrajectories trajectories(2, options, 3);
  RenderOptions render;
  render.near = 0.5;
  render.far = 3.0;
  render.max_samples_per_ray = 16;
  PatchBatch batch = TestBatch();
  RenderOutput sharp = Render(field, MakeBatchRays(batch, cameras, nullptr), render);
  RenderOutput virt = Render(field, MakeBatchRays(batch, cameras, &trajectories), render);
  at::Tensor blurry = MeanOverVirtualCameras(virt.rgb, 7);
  ASSERT_EQ(blurry.sizes(), sharp.rgb.sizes());
  EXPECT_GT(sharp.rgb.abs().sum().item<float>(), 0.0f);
  EXPECT_TRUE(at::allclose(blurry, sharp.rgb, 1e-5, 1e-6));
  EXPECT_TRUE(at::allclose(SelectVirtualCamera(virt.rgb, 7, 3), sharp.rgb, 1e-5, 1e-6));
  at::Tensor loss = (EncodeSrgbForLoss(blurry) - 0.3).pow(2).mean();
  loss.backward();
  at::Tensor grad = trajectories.parameters().grad();
  ASSERT_TRUE(grad.defined());
  EXPECT_TRUE(at::isfinite(grad).all().item<bool>());
  EXPECT_GT(grad.abs().sum().item<float>(), 0.0f);
}

TEST(BlurFormation, SrgbEncodingForLossHasFiniteGradientAtZero) {
  at::Tensor x = at::tensor({0.0f, 1e-9f, 0.002f, 0.5f, 1.0f, 1.5f}).set_requires_grad(true);
  EncodeSrgbForLoss(x).sum().backward();
  EXPECT_TRUE(at::isfinite(x.grad()).all().item<bool>());
  EXPECT_GT(x.grad()[3].item<float>(), 0.0f);
}

}  // namespace
}  // namespace wsnerf
