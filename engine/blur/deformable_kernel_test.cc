#include "engine/blur/deformable_kernel.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/testing.h"
#include "engine/field/field.h"
#include "engine/field/renderer.h"

namespace wsnerf {
namespace {

Camera TestCamera(int width, int height) {
  Camera c;
  c.width = width;
  c.height = height;
  c.fx = 40.0;
  c.fy = 42.0;
  c.cx = width / 2.0;
  c.cy = height / 2.0;
  c.world_from_camera = Eigen::Matrix4d::Identity();
  c.world_from_camera.block<3, 3>(0, 0) =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1.0, -0.4).normalized()).toRotationMatrix();
  c.world_from_camera.block<3, 1>(0, 3) = Eigen::Vector3d(0.1, -0.2, 0.3);
  return c;
}

TrainingCameras TwoCameras() {
  Camera a = TestCamera(32, 24), b = TestCamera(40, 30);
  b.world_from_camera(0, 3) += 0.5;
  return TrainingCameras({a, b});
}

PatchBatch TwoPatchBatch(int patch_size) {
  PatchBatch batch;
  batch.patch_size = patch_size;
  batch.slots = {1, 0};
  batch.x0 = {3, 5};
  batch.y0 = {2, 7};
  batch.pixels = at::cat({PatchPixels(3, 2, patch_size, patch_size),
                          PatchPixels(5, 7, patch_size, patch_size)},
                         0);
  batch.targets = at::zeros({2, patch_size, patch_size, 3});
  return batch;
}

DeformableKernelOptions SmallKernel() {
  DeformableKernelOptions o;
  o.view_embedding = 8;
  o.hidden_layers = 2;
  o.hidden_width = 16;
  return o;
}

TEST(DeformableKernel, ShapesAndWeights) {
  DeformableKernelOptions options = SmallKernel();
  DeformableKernel kernel(2, options, 3);
  PatchBatch batch = TwoPatchBatch(4);
  KernelOutput out = kernel.ForBatch(batch, TwoCameras(), /*jitter=*/true);
  const int64_t n = batch.NumRays(), k = options.num_points;
  EXPECT_EQ(out.pixel_offsets.sizes(), (std::vector<int64_t>{n, k, 2}));
  EXPECT_EQ(out.origin_offsets.sizes(), (std::vector<int64_t>{n, k, 2}));
  EXPECT_EQ(out.weights.sizes(), (std::vector<int64_t>{n, k}));
  EXPECT_EQ(out.align.dim(), 0);
  EXPECT_EQ(out.NumPoints(), k);
  // Softmax weights: positive, sum 1 per pixel.
  EXPECT_TRUE((out.weights > 0).all().item<bool>());
  EXPECT_TRUE(at::allclose(out.weights.sum(1), at::ones({n}), 1e-6, 1e-6));
  // The free points moved (the kernel is not the identity), within the window plus the MLP's
  // output scale.
  EXPECT_GT(out.pixel_offsets.narrow(1, 1, k - 1).abs().max().item<double>(), 1e-3);
  // Parameters: canonical points, view embeddings and the MLP layers (2 trunk + 2 head).
  EXPECT_EQ(kernel.canonical().sizes(), (std::vector<int64_t>{2, k, 2}));
  EXPECT_EQ(kernel.view_embeddings().sizes(), (std::vector<int64_t>{2, 8}));
  EXPECT_EQ(kernel.parameters().size(), 2u + 2 * 4);
  // Positional encoding: D (1 + 2 n) channels.
  EXPECT_EQ(PositionalEncoding(at::zeros({3, 2}), 2).size(-1), 10);
  EXPECT_EQ(PositionalEncoding(at::zeros({3, 2}), 0).size(-1), 2);
  // Same seed, same kernel; another seed, another one.
  DeformableKernel same(2, options, 3), other(2, options, 4);
  EXPECT_TRUE(at::equal(same.canonical(), kernel.canonical()));
  EXPECT_FALSE(at::equal(other.canonical(), kernel.canonical()));
}

TEST(DeformableKernel, FirstPointIsExactlyTheOriginalRay) {
  DeformableKernel kernel(2, SmallKernel(), 5);
  PatchBatch batch = TwoPatchBatch(4);
  TrainingCameras cameras = TwoCameras();
  KernelOutput out = kernel.ForBatch(batch, cameras, /*jitter=*/true);
  EXPECT_EQ(out.pixel_offsets.select(1, 0).abs().max().item<float>(), 0.0f);
  EXPECT_EQ(out.origin_offsets.select(1, 0).abs().max().item<float>(), 0.0f);
  EXPECT_EQ(out.align.item<float>(), 0.0f);
  Rays rays = KernelBatchRays(batch, cameras, out);
  Rays plain = MakeBatchRays(batch, cameras, nullptr);
  const int64_t k = out.NumPoints();
  ASSERT_EQ(rays.Size(), plain.Size() * k);
  at::Tensor first_o = rays.origins.view({-1, k, 3}).select(1, 0);
  at::Tensor first_d = rays.directions.view({-1, k, 3}).select(1, 0);
  EXPECT_TRUE(at::allclose(first_o, plain.origins, 0, 1e-6));
  EXPECT_TRUE(at::allclose(first_d, plain.directions, 1e-6, 1e-6));
  // The other points are different rays.
  EXPECT_GT((rays.directions.view({-1, k, 3}).select(1, 1) - plain.directions).abs().max()
                .item<double>(), 1e-5);

  // Free (official) reference point: offsets are nonzero and the alignment loss measures them.
  DeformableKernelOptions free_options = SmallKernel();
  free_options.anchor_first_point = false;
  DeformableKernel free_kernel(2, free_options, 5);
  KernelOutput f = free_kernel.ForBatch(batch, cameras, /*jitter=*/false);
  const double expected = f.pixel_offsets.select(1, 0).abs().mean().item<double>() +
                          10 * f.origin_offsets.select(1, 0).abs().mean().item<double>();
  EXPECT_GT(expected, 0.0);
  EXPECT_NEAR(f.align.item<double>(), expected, 1e-6 * expected);
}

TEST(DeformableKernel, RayOffsetsFollowTheCameraModel) {
  // One pixel, hand-made offsets: pixel offset (du, dv) moves the direction by (du/fx, dv/fy) in
  // the camera plane; origin offset (tx, ty) moves the origin and keeps the unit-depth point.
  TrainingCameras cameras = TwoCameras();
  PatchBatch batch;
  batch.patch_size = 1;
  batch.slots = {0};
  batch.x0 = {4};
  batch.y0 = {6};
  batch.pixels = PatchPixels(4, 6, 1, 1);
  KernelOutput k;
  k.pixel_offsets = at::tensor({0.0f, 0.0f, 2.0f, -1.0f}).view({1, 2, 2});
  k.origin_offsets = at::tensor({0.0f, 0.0f, 0.03f, 0.01f}).view({1, 2, 2});
  k.weights = at::full({1, 2}, 0.5f);
  Rays rays = KernelBatchRays(batch, cameras, k);
  const Camera& c = cameras.camera(0);
  const Eigen::Matrix3d r = c.world_from_camera.block<3, 3>(0, 0);
  const Eigen::Vector3d t = c.world_from_camera.block<3, 1>(0, 3);
  const Eigen::Vector3d d((4.5 + 2.0 - c.cx) / c.fx - 0.03, (6.5 - 1.0 - c.cy) / c.fy - 0.01, 1.0);
  const Eigen::Vector3d o = r * Eigen::Vector3d(0.03, 0.01, 0.0) + t;
  const Eigen::Vector3d dw = r * d;
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(rays.directions[1][i].item<double>(), dw[i], 1e-6);
    EXPECT_NEAR(rays.origins[1][i].item<double>(), o[i], 1e-6);
  }
  // The unit-depth point of the shifted ray is the offset pixel's unit-depth point.
  const Eigen::Vector3d p = o + dw;
  const Eigen::Vector3d expected_p =
      r * Eigen::Vector3d((4.5 + 2.0 - c.cx) / c.fx, (6.5 - 1.0 - c.cy) / c.fy, 1.0) + t;
  EXPECT_LT((p - expected_p).norm(), 1e-6);
}

FieldOptions TinyField() {
  FieldOptions f;
  f.encoding.num_levels = 4;
  f.encoding.log2_table_size = 10;
  f.encoding.max_resolution = 64;
  f.encoding.init_scale = 0.5;  // a visibly non-constant random field
  f.density_hidden_width = 16;
  f.color_hidden_width = 16;
  f.precision = "fp32";
  f.contraction.type = ContractionType::kAabb;
  f.contraction.center = {0, 0, 2};
  f.contraction.half_extent = {3, 3, 3};
  return f;
}

RenderOptions DeterministicRender() {
  RenderOptions r;
  r.near = 0.5;
  r.far = 4.0;
  r.max_samples_per_ray = 24;
  r.stratified = false;
  r.random_background = false;
  r.use_occupancy = false;
  return r;
}

TEST(DeformableKernel, GradientsReachEmbeddingsCanonicalPointsAndMlp) {
  at::manual_seed(0);
  RadianceField field(TinyField());
  DeformableKernel kernel(2, SmallKernel(), 7);
  PatchBatch batch = TwoPatchBatch(4);
  TrainingCameras cameras = TwoCameras();
  KernelOutput out = kernel.ForBatch(batch, cameras, /*jitter=*/true);
  Rays rays = KernelBatchRays(batch, cameras, out);
  RenderOutput render = Render(field, rays, DeterministicRender());
  at::Tensor blurry = WeightedOverPoints(render.rgb, out.weights);
  ASSERT_EQ(blurry.sizes(), (std::vector<int64_t>{batch.NumRays(), 3}));
  blurry.pow(2).sum().backward();
  for (const auto& item : kernel.named_parameters()) {
    ASSERT_TRUE(item.value().grad().defined()) << item.key();
    EXPECT_TRUE(at::isfinite(item.value().grad()).all().item<bool>()) << item.key();
    EXPECT_GT(item.value().grad().abs().max().item<double>(), 0.0) << item.key();
  }
  // Both training views' embeddings receive gradient (both are in the batch).
  at::Tensor g = kernel.view_embeddings().grad();
  EXPECT_GT(g[0].abs().max().item<double>(), 0.0);
  EXPECT_GT(g[1].abs().max().item<double>(), 0.0);
}

TEST(DeformableKernel, ZeroOffsetsReproduceThePlainRender) {
  at::manual_seed(1);
  RadianceField field(TinyField());
  DeformableKernelOptions options = SmallKernel();
  options.jitter = 0;
  DeformableKernel kernel(2, options, 9);
  {
    // Canonical points at 0 and a zero output layer: every offset is exactly 0, weights 1/K.
    at::NoGradGuard no_grad;
    for (auto& item : kernel.named_parameters()) {
      if (item.key() == "canonical" || item.key().rfind("head_out", 0) == 0) item.value().zero_();
    }
  }
  PatchBatch batch = TwoPatchBatch(4);
  TrainingCameras cameras = TwoCameras();
  KernelOutput out = kernel.ForBatch(batch, cameras, /*jitter=*/true);
  EXPECT_EQ(out.pixel_offsets.abs().max().item<float>(), 0.0f);
  EXPECT_EQ(out.origin_offsets.abs().max().item<float>(), 0.0f);
  EXPECT_TRUE(at::allclose(out.weights, at::full_like(out.weights, 1.0 / options.num_points)));
  at::NoGradGuard no_grad;
  at::Tensor blurry =
      WeightedOverPoints(Render(field, KernelBatchRays(batch, cameras, out), DeterministicRender()).rgb,
                         out.weights);
  at::Tensor plain = Render(field, MakeBatchRays(batch, cameras, nullptr), DeterministicRender()).rgb;
  EXPECT_GT(plain.std().item<double>(), 1e-4);  // the comparison can fail
  EXPECT_TRUE(at::allclose(blurry, plain, 1e-5, 1e-6))
      << (blurry - plain).abs().max().item<double>();
  // Arbitrary weights of K identical rays give the same colour too.
  at::Tensor w = at::softmax(at::randn({batch.NumRays(), options.num_points}), 1);
  at::Tensor stacked = plain.repeat_interleave(options.num_points, 0);
  EXPECT_TRUE(at::allclose(WeightedOverPoints(stacked, w), plain, 1e-5, 1e-6));
}

TEST(DeformableKernel, CheckRejectsBadOptions) {
  EXPECT_NO_THROW(DeformableKernelOptions().Check());
  auto rejects = [](auto edit) {
    DeformableKernelOptions o;
    edit(o);
    EXPECT_THROW(o.Check(), UserError);
  };
  rejects([](DeformableKernelOptions& o) { o.num_points = 1; });
  rejects([](DeformableKernelOptions& o) { o.num_points = 65; });
  rejects([](DeformableKernelOptions& o) { o.view_embedding = -1; });
  rejects([](DeformableKernelOptions& o) { o.point_frequencies = -1; });
  rejects([](DeformableKernelOptions& o) { o.pixel_frequencies = 17; });
  rejects([](DeformableKernelOptions& o) { o.hidden_layers = 0; });
  rejects([](DeformableKernelOptions& o) { o.hidden_width = 0; });
  rejects([](DeformableKernelOptions& o) { o.window = 0; });
  rejects([](DeformableKernelOptions& o) { o.window = std::nan(""); });
  rejects([](DeformableKernelOptions& o) { o.init_radius = -0.1; });
  rejects([](DeformableKernelOptions& o) { o.jitter = -1; });
  rejects([](DeformableKernelOptions& o) { o.origin_scale = -1; });
  rejects([](DeformableKernelOptions& o) { o.align_weight = -1; });
  rejects([](DeformableKernelOptions& o) { o.align_end_fraction = 1.5; });
  rejects([](DeformableKernelOptions& o) { o.start_fraction = 1.0; });

  EXPECT_EQ(ParseBlurKernel("none"), BlurKernel::kNone);
  EXPECT_EQ(ParseBlurKernel("dsk"), BlurKernel::kDeformableSparse);
  EXPECT_EQ(BlurKernelName(ParseBlurKernel("dsk")), "dsk");
  EXPECT_THROW(ParseBlurKernel("DSK"), UserError);
  EXPECT_THROW(ParseBlurKernel(""), UserError);
}

}  // namespace
}  // namespace wsnerf
