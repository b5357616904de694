#include "engine/field/ray_marching.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "core/error.h"

namespace wsnerf {
namespace {

struct RayBatch {
  at::Tensor o, d;
};

RayBatch ForwardRays(int64_t n) {
  RayBatch b;
  b.o = at::rand({n, 3}) * 0.4 - 0.2;
  b.o.select(1, 2).fill_(-1.5);
  b.d = at::rand({n, 3}) * 0.6 - 0.3;
  b.d.select(1, 2).fill_(1.0);  // camera-style directions (z = 1, not normalized)
  return b;
}

void ExpectSame(const PackedSamples& a, const PackedSamples& b) {
  ASSERT_EQ(a.NumSamples(), b.NumSamples());
  EXPECT_TRUE(at::equal(a.ray_offsets, b.ray_offsets));
  EXPECT_TRUE(at::equal(a.ray_indices, b.ray_indices));
  EXPECT_TRUE(at::equal(a.t, b.t));
  EXPECT_TRUE(at::equal(a.dt, b.dt));
}

TEST(RayMarching, FusedMatchesReferenceWithAndWithoutGrid) {
  at::manual_seed(6);
  RayBatch rays = ForwardRays(300);
  MarchOptions mo;
  mo.near = 0.2;
  mo.far = 4.0;
  mo.max_samples = 48;
  for (ContractionType type : {ContractionType::kAabb, ContractionType::kMipNerf360}) {
    ContractionOptions c;
    c.type = type;
    c.half_extent = {1.0, 1.0, 1.0};
    const int res = 16;
    at::Tensor occ = (at::rand({res * res * res}) > 0.6).to(at::kByte);
    at::Tensor jitter = at::rand({300});
    for (bool use_grid : {false, true}) {
      at::Tensor g = use_grid ? occ : at::Tensor();
      PackedSamples a = MarchRays(rays.o, rays.d, mo, c, jitter, g, res);
      PackedSamples b = MarchRaysReference(rays.o, rays.d, mo, c, jitter, g, res);
      ExpectSame(a, b);
      EXPECT_GT(a.NumSamples(), 0);
      // Only the grid (or leaving the aabb box) removes samples; mipnerf360 covers all space.
      if (use_grid || type == ContractionType::kAabb) {
        EXPECT_LT(a.NumSamples(), 300 * 48);
      }
    }
  }
}

TEST(RayMarching, SamplesAreOrderedAndInsideInterval) {
  at::manual_seed(7);
  RayBatch rays = ForwardRays(50);
  MarchOptions mo;
  mo.near = 0.5;
  mo.far = 2.5;
  mo.max_samples = 20;
  ContractionOptions c;
  PackedSamples s = MarchRays(rays.o, rays.d, mo, c, at::Tensor(), at::Tensor(), 1);
  // mipnerf360 covers all of space: every step is kept, at the midpoints.
  ASSERT_EQ(s.NumSamples(), 50 * 20);
  at::Tensor t = s.t.view({50, 20});
  EXPECT_TRUE((t.slice(1, 1) > t.slice(1, 0, 19)).all().item<bool>());
  EXPECT_NEAR(t[0][0].item<float>(), 0.5 + 0.05, 1e-6);
  EXPECT_NEAR(s.dt[0].item<float>(), 0.1, 1e-6);
}

TEST(RayMarching, ThreadCountsGiveIdenticalResults) {
  at::manual_seed(21);
  RayBatch rays = ForwardRays(2000);
  MarchOptions mo;
  mo.far = 3.0;
  ContractionOptions c;
  c.type = ContractionType::kAabb;
  at::Tensor occ = (at::rand({16 * 16 * 16}) > 0.5).to(at::kByte);
  const int saved = at::get_num_threads();
  at::Tensor jitter = at::rand({2000});
  at::set_num_threads(1);
  PackedSamples a = MarchRays(rays.o, rays.d, mo, c, jitter, occ, 16);
  at::set_num_threads(2);
  PackedSamples b = MarchRays(rays.o, rays.d, mo, c, jitter, occ, 16);
  at::set_num_threads(saved);
  ExpectSame(a, b);
}

TEST(RayMarching, EmptyGridSkipsEverything) {
  RayBatch rays = ForwardRays(10);
  MarchOptions mo;
  ContractionOptions c;
  at::Tensor occ = at::zeros({8 * 8 * 8}, at::kByte);
  PackedSamples s = MarchRays(rays.o, rays.d, mo, c, at::Tensor(), occ, 8);
  EXPECT_EQ(s.NumSamples(), 0);
  EXPECT_EQ(s.ray_offsets.size(0), 11);
}

// Check() names the offending field; the defaults pass.
TEST(RayMarching, OptionsCheckRejectsBadIntervalsAndCounts) {
  EXPECT_NO_THROW(MarchOptions().Check());
  const auto message = [](const MarchOptions& o) -> std::string {
    try {
      o.Check();
    } catch (const UserError& e) {
      return e.what();
    }
    return "";
  };
  MarchOptions o;
  o.near = -0.1;
  EXPECT_NE(message(o).find("near must be finite and >= 0"), std::string::npos) << message(o);
  o = MarchOptions();
  o.near = std::nan("");
  EXPECT_NE(message(o).find("near"), std::string::npos);
  o = MarchOptions();
  o.near = 2.0;
  o.far = 2.0;
  EXPECT_NE(message(o).find("far must be finite and > near"), std::string::npos) << message(o);
  o = MarchOptions();
  o.far = INFINITY;
  EXPECT_NE(message(o).find("far must be finite"), std::string::npos);
  o = MarchOptions();
  o.max_samples = 0;
  EXPECT_NE(message(o).find("max_samples must be >= 1"), std::string::npos) << message(o);
  // MarchRays checks its options too, before touching the rays.
  RayBatch rays = ForwardRays(4);
  EXPECT_THROW(MarchRays(rays.o, rays.d, o, ContractionOptions(), at::Tensor(), at::Tensor(), 1),
               UserError);
}

}  // namespace
}  // namespace wsnerf
