#include "engine/field/patch_sampler.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace wsnerf {
namespace {

std::vector<at::Tensor> Images() {
  // Pixel value encodes (slot, x, y) so that targets can be checked against coordinates.
  std::vector<at::Tensor> images;
  for (int slot = 0; slot < 3; ++slot) {
    at::Tensor image = at::empty({20, 30, 3}, at::kFloat);
    for (int y = 0; y < 20; ++y)
      for (int x = 0; x < 30; ++x) {
        image[y][x][0] = slot;
        image[y][x][1] = x;
        image[y][x][2] = y;
      }
    images.push_back(image);
  }
  return images;
}

TEST(PatchSampler, ShapesAndTargetsMatchPixels) {
  PatchSamplerOptions options;
  options.patch_size = 4;
  options.num_patches = 5;
  PatchSampler sampler(options, Images(), 7);
  PatchBatch batch = sampler.Sample();
  EXPECT_EQ(batch.NumPatches(), 5);
  EXPECT_EQ(batch.NumRays(), 80);
  ASSERT_EQ(batch.pixels.sizes(), (at::IntArrayRef{80, 2}));
  ASSERT_EQ(batch.targets.sizes(), (at::IntArrayRef{5, 4, 4, 3}));
  for (int p = 0; p < 5; ++p) {
    EXPECT_GE(batch.x0[p], 0);
    EXPECT_LE(batch.x0[p], 26);
    EXPECT_LE(batch.y0[p], 16);
    for (int i = 0; i < 16; ++i) {
      const float u = batch.pixels[p * 16 + i][0].item<float>();
      const float v = batch.pixels[p * 16 + i][1].item<float>();
      const int dy = i / 4, dx = i % 4;
      EXPECT_FLOAT_EQ(u, batch.x0[p] + dx + 0.5f);
      EXPECT_FLOAT_EQ(v, batch.y0[p] + dy + 0.5f);
      EXPECT_FLOAT_EQ(batch.targets[p][dy][dx][0].item<float>(), batch.slots[p]);
      EXPECT_FLOAT_EQ(batch.targets[p][dy][dx][1].item<float>(), u - 0.5f);
      EXPECT_FLOAT_EQ(batch.targets[p][dy][dx][2].item<float>(), v - 0.5f);
    }
  }
}

TEST(PatchSampler, ScatterPatchesFollowThePatchesOfTheStep) {
  PatchSamplerOptions options;
  options.patch_size = 8;
  options.num_patches = 2;
  options.scatter_patch_size = 2;
  options.scatter_patches = 6;
  EXPECT_EQ(options.RaysPerBatch(), 2 * 64 + 6 * 4);
  PatchSampler sampler(options, Images(), 7);
  const PatchBatch patches = sampler.Sample();
  const PatchBatch scatter = sampler.SampleScatter();
  EXPECT_EQ(patches.NumRays(), 128);
  ASSERT_EQ(scatter.NumPatches(), 6);
  EXPECT_EQ(scatter.patch_size, 2);
  ASSERT_EQ(scatter.targets.sizes(), (at::IntArrayRef{6, 2, 2, 3}));
  for (int p = 0; p < 6; ++p) {
    const float u = scatter.pixels[p * 4][0].item<float>();
    EXPECT_FLOAT_EQ(scatter.targets[p][0][0][1].item<float>(), u - 0.5f);
    EXPECT_FLOAT_EQ(scatter.targets[p][0][0][0].item<float>(), scatter.slots[p]);
  }
}

TEST(PatchSampler, NoScatterPatchesDrawTheSameBatchesAsBefore) {
  // scatter_patches = 0 must not consume draws: runs configured before the option existed keep
  // their batches, so their results stay bit-identical.
  PatchSamplerOptions options;
  options.patch_size = 3;
  options.num_patches = 4;
  PatchSampler plain(options, Images(), 5), with_calls(options, Images(), 5);
  for (int step = 0; step < 3; ++step) {
    const PatchBatch a = plain.Sample();
    const PatchBatch b = with_calls.Sample();
    EXPECT_EQ(with_calls.SampleScatter().NumPatches(), 0);
    EXPECT_TRUE(at::equal(a.pixels, b.pixels));
  }
}

TEST(PatchSampler, RejectsScatterPatchesLargerThanTheImages) {
  PatchSamplerOptions options;
  options.patch_size = 4;
  options.num_patches = 1;
  options.scatter_patch_size = 25;
  options.scatter_patches = 1;
  EXPECT_THROW(PatchSampler(options, Images(), 1), UserError);
  options.scatter_patches = -1;
  EXPECT_THROW(options.Check(), UserError);
}

TEST(PatchSampler, SeededAndResumable) {
  PatchSamplerOptions options;
  options.patch_size = 3;
  options.num_patches = 8;
  PatchSampler a(options, Images(), 1), b(options, Images(), 1), c(options, Images(), 2);
  PatchBatch ba = a.Sample(), bb = b.Sample(), bc = c.Sample();
  EXPECT_TRUE(at::equal(ba.pixels, bb.pixels));
  EXPECT_EQ(ba.slots, bb.slots);
  EXPECT_FALSE(at::equal(ba.pixels, bc.pixels) && ba.slots == bc.slots);
  const std::string state = a.SaveState();
  PatchBatch next = a.Sample();
  PatchSampler d(options, Images(), 99);
  d.LoadState(state);
  PatchBatch resumed = d.Sample();
  EXPECT_TRUE(at::equal(next.pixels, resumed.pixels));
  EXPECT_EQ(next.slots, resumed.slots);
}

TEST(PatchSampler, CoversAllSlotsAndPositions) {
  PatchSamplerOptions options;
  options.patch_size = 16;
  options.num_patches = 16;
  PatchSampler sampler(options, Images(), 3);
  std::set<int> slots, xs;
  for (int i = 0; i < 50; ++i) {
    PatchBatch batch = sampler.Sample();
    slots.insert(batch.slots.begin(), batch.slots.end());
    xs.insert(batch.x0.begin(), batch.x0.end());
  }
  EXPECT_EQ(slots.size(), 3u);
  EXPECT_EQ(xs.size(), 15u);  // x0 in [0, 30 - 16]
}

TEST(PatchSampler, RejectsBadOptions) {
  PatchSamplerOptions options;
  options.patch_size = 21;  // larger than the 20-pixel-high images
  EXPECT_THROW(PatchSampler(options, Images(), 1), UserError);
  options.patch_size = 0;
  EXPECT_THROW(options.Check(), UserError);
  EXPECT_THROW(PatchSampler(PatchSamplerOptions{}, {}, 1), UserError);
}

}  // namespace
}  // namespace wsnerf
