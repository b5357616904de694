#include "engine/field/renderer.h"

#include <gtest/gtest.h>
#include <torch/optim/adam.h>

#include <cmath>

#include "core/error.h"

namespace wsnerf {
namespace {

FieldOptions TinyField() {
  FieldOptions o;
  o.encoding.num_levels = 8;
  o.encoding.log2_table_size = 12;
  o.encoding.base_resolution = 8;
  o.encoding.max_resolution = 128;
  o.density_hidden_width = 32;
  o.color_hidden_width = 32;
  o.color_hidden_layers = 1;
  o.contraction.type = ContractionType::kAabb;
  return o;
}

// Orthographic rays along +z over a grid of (x,y) in [-0.8,0.8]^2, starting at z = -1.5.
Rays GridRays(int side) {
  at::Tensor lin = at::linspace(-0.8, 0.8, side);
  auto grid = at::meshgrid({lin, lin}, "ij");
  const int64_t n = int64_t(side) * side;
  at::Tensor o = at::stack({grid[0].reshape({n}), grid[1].reshape({n}),
                            at::full({n}, -1.5f)}, 1);
  at::Tensor d = at::zeros({n, 3});
  d.select(1, 2).fill_(1.0);
  return {o.contiguous(), d};
}

RenderOptions Options() {
  RenderOptions r;
  r.near = 0.5;
  r.far = 2.5;
  r.max_samples_per_ray = 24;
  return r;
}

TEST(Renderer, ShapesAndGradientsToRays) {
  at::manual_seed(13);
  RadianceField field(TinyField());
  Rays rays = GridRays(8);
  rays.origins.requires_grad_(true);
  rays.directions.requires_grad_(true);
  RenderOutput out = Render(field, rays, Options());
  ASSERT_EQ(out.rgb.sizes(), (std::vector<int64_t>{64, 3}));
  ASSERT_EQ(out.depth.sizes(), (std::vector<int64_t>{64}));
  EXPECT_EQ(out.num_samples, 64 * 24);
  (out.rgb.sum() + out.depth.sum()).backward();
  EXPECT_GT(rays.origins.grad().abs().sum().item<double>(), 0);
  EXPECT_GT(rays.directions.grad().abs().sum().item<double>(), 0);
  EXPECT_TRUE(at::isfinite(rays.directions.grad()).all().item<bool>());
}

// The gradient w.r.t. a ray origin agrees with a central difference (float, loose tolerance:
// the hash grid is piecewise trilinear, the step small enough to stay mostly inside cells).
TEST(Renderer, OriginGradientMatchesFiniteDifference) {
  at::manual_seed(14);
  FieldOptions fo = TinyField();
  fo.encoding.init_scale = 0.5;  // a non-trivial field
  fo.encoding.num_levels = 3;    // coarse cells: the differences rarely cross a cell face
  fo.encoding.base_resolution = 4;
  fo.encoding.max_resolution = 16;
  // Float32: a central difference over 1e-3 of a bf16 function measures its rounding (bf16 is
  // checked against float32 in mixed_precision_test.cc).
  fo.precision = "fp32";
  RadianceField field(fo);
  Rays rays = GridRays(3);
  // Off the symmetric grid: x = 0 or +-0.8 lands exactly on cell faces of these levels.
  rays.origins = rays.origins + at::rand({9, 3}) * 0.05;
  at::Tensor w = at::randn({9, 3});
  auto loss = [&](const at::Tensor& o) {
    return (Render(field, Rays{o, rays.directions}, Options()).rgb * w).sum();
  };
  at::Tensor o = rays.origins.clone().requires_grad_(true);
  loss(o).backward();
  const double eps = 5e-4;
  int checked = 0;
  for (int64_t i = 0; i < 9; ++i) {
    for (int k = 0; k < 2; ++k) {
      at::Tensor op = rays.origins.clone(), om = rays.origins.clone();
      op[i][k] += eps;
      om[i][k] -= eps;
      const double fd = (loss(op).item<double>() - loss(om).item<double>()) / (2 * eps);
      const double g = o.grad()[i][k].item<double>();
      EXPECT_NEAR(g, fd, 0.02 * std::max(0.1, std::abs(fd))) << "ray " << i << " axis " << k;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 18);
}

TEST(Renderer, EmptyOccupancyGivesBackground) {
  RadianceField field(TinyField());
  OccupancyGrid grid;
  grid.SetValues(at::zeros({64 * 64 * 64}));  // nothing above the threshold
  RenderOptions r = Options();
  r.background = {0.25, 0.5, 1.0};
  RenderOutput out = Render(field, GridRays(4), r, &grid);
  EXPECT_EQ(out.num_samples, 0);
  EXPECT_NEAR(out.rgb.select(1, 1).mean().item<double>(), 0.5, 1e-6);
  r.use_occupancy = false;
  EXPECT_EQ(Render(field, GridRays(4), r, &grid).num_samples, 16 * 24);
}

TEST(Renderer, NoGradChunksMatchOneCall) {
  at::manual_seed(15);
  RadianceField field(TinyField());
  Rays rays = GridRays(10);
  RenderOutput a = RenderNoGrad(field, rays, Options(), nullptr, 7);
  RenderOutput b = Render(field, rays, Options());
  EXPECT_TRUE(at::allclose(a.rgb, b.rgb.detach(), 1e-6, 1e-6));
  EXPECT_FALSE(a.rgb.requires_grad());
  EXPECT_EQ(a.num_samples, b.num_samples);
}

TEST(Renderer, StratifiedIsDeterministicForASeed) {
  RadianceField field(TinyField());
  RenderOptions r = Options();
  r.stratified = true;
  at::manual_seed(16);
  at::Tensor a = RenderNoGrad(field, GridRays(6), r).rgb;
  at::manual_seed(16);
  at::Tensor b = RenderNoGrad(field, GridRays(6), r).rgb;
  EXPECT_TRUE(at::equal(a, b));
}

TEST(Renderer, CheckRejectsBadOptions) {
  RenderOptions r;
  r.far = r.near;
  EXPECT_THROW(r.Check(), UserError);
}

TEST(OccupancyGrid, ThresholdRuleAndUpdate) {
  OccupancyGridOptions go;
  go.resolution = 8;
  go.warmup_steps = 2;
  OccupancyGrid grid(go);
  EXPECT_EQ(grid.OccupiedFraction(), 1.0);  // before any update everything is occupied
  at::Tensor v = at::zeros({512});
  v.slice(0, 0, 128).fill_(0.5);  // mean 0.125 -> threshold min(0.125, 0.01) = 0.01
  grid.SetValues(v);
  EXPECT_NEAR(grid.OccupiedFraction(), 0.25, 1e-9);
  // Dense field (sigma ~ e^9): every evaluated cell becomes occupied.
  FieldOptions fo = TinyField();
  fo.density_bias = 10;
  RadianceField dense(fo);
  grid.Update(dense, 0, 0.01);
  EXPECT_EQ(grid.OccupiedFraction(), 1.0);
  EXPECT_GT(grid.values().min().item<double>(), 0.01);
  // After warm-up, the subset update path and the every-N logic.
  EXPECT_FALSE(grid.UpdateEveryNSteps(dense, 17, 0.01));
  EXPECT_TRUE(grid.UpdateEveryNSteps(dense, 32, 0.01));
  EXPECT_EQ(grid.OccupiedFraction(), 1.0);
  EXPECT_THROW(grid.SetValues(at::zeros({7})), UserError);
}

// nerfacc's rule marks cells above min(mean, threshold) occupied; a grid without structure (an
// untrained field) must stay occupied even below the threshold, or no sample would ever reach
// the field.
TEST(OccupancyGrid, GridWithoutStructureStaysOccupied) {
  OccupancyGridOptions go;
  go.resolution = 8;
  go.threshold = 0.05;
  OccupancyGrid grid(go);
  grid.SetValues(at::full({512}, 0.02f));
  EXPECT_EQ(grid.OccupiedFraction(), 1.0);
  // Rounding-level differences (0.5%, as adjacent bf16 levels of the raw density) are no structure.
  at::Tensor r = at::full({512}, 0.02f);
  r.slice(0, 0, 100).fill_(0.0201f);
  grid.SetValues(r);
  EXPECT_EQ(grid.OccupiedFraction(), 1.0);
  // Structure: half the cells at 0.03, half at 0.01 -> mean 0.02 < threshold -> the dense half.
  at::Tensor v = at::full({512}, 0.01f);
  v.slice(0, 0, 256).fill_(0.03f);
  grid.SetValues(v);
  EXPECT_NEAR(grid.OccupiedFraction(), 0.5, 1e-9);
  // An untrained field (tables ~1e-4: the same density everywhere up to 1e-4 relative) whose
  // opacity (0.37 * 0.1) lies below the threshold.
  at::manual_seed(18);
  RadianceField field(TinyField());
  grid.Update(field, 0, 0.1);
  EXPECT_LT(grid.values().max().item<double>(), go.threshold);
  EXPECT_EQ(grid.OccupiedFraction(), 1.0);
}

// The field learns a simple scene: an emissive plane whose colour varies smoothly in x and y,
// seen by orthographic rays. The loss must drop far below its initial value.
TEST(Renderer, TinyFitReducesLoss) {
  at::manual_seed(17);
  RadianceField field(TinyField());
  Rays rays = GridRays(20);
  at::Tensor xy = rays.origins.slice(1, 0, 2);
  at::Tensor target = at::cat({(xy + 1) * 0.5, at::full({400, 1}, 0.3f)}, 1);
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(field.GridParameters(), std::make_unique<torch::optim::AdamOptions>(3e-2));
  groups.emplace_back(field.MlpParameters(), std::make_unique<torch::optim::AdamOptions>(1e-2));
  torch::optim::Adam adam(std::move(groups), torch::optim::AdamOptions(1e-2));
  RenderOptions r = Options();
  r.stratified = true;
  double first = 0, last = 0;
  for (int step = 0; step < 80; ++step) {
    adam.zero_grad();
    at::Tensor loss = (Render(field, rays, r).rgb - target).pow(2).mean();
    loss.backward();
    adam.step();
    if (step == 0) first = loss.item<double>();
    last = loss.item<double>();
  }
  r.stratified = false;
  const double eval = (RenderNoGrad(field, rays, r).rgb - target).pow(2).mean().item<double>();
  EXPECT_LT(last, 0.1 * first) << "first " << first << " last " << last;
  EXPECT_LT(eval, 2e-3) << "PSNR " << -10 * std::log10(eval);
}

}  // namespace
}  // namespace wsnerf

namespace wsnerf {
namespace {

TEST(Renderer, PruningSkipsSamplesBehindOpaqueMatterAndKeepsTheImage) {
  at::manual_seed(21);
  FieldOptions opaque = TinyField();
  opaque.density_bias = 3.0;  // sigma ~ 20 everywhere: tau per step ~ 1.7
  RadianceField field(opaque);
  Rays rays = GridRays(8);
  RenderOptions full = Options();
  full.prune.early_stop_eps = 0;
  RenderOptions pruned = Options();  // default early_stop_eps = 1e-4
  RenderOutput a = RenderNoGrad(field, rays, full);
  RenderOutput b = RenderNoGrad(field, rays, pruned);
  EXPECT_EQ(a.num_samples, a.num_marched_samples);
  EXPECT_EQ(b.num_marched_samples, a.num_samples);
  EXPECT_LT(b.num_samples, a.num_samples / 2);
  EXPECT_LT((a.rgb - b.rgb).abs().max().item<double>(), 1e-3);
}

// A render without autograd shades the rows of the trunk that decided the pruning instead of
// querying the kept samples again: the image must be the one the queried path gives (the path
// with autograd), bit for bit, with samples pruned and without.
TEST(Renderer, NoGradRenderReusesThePruningTrunkBitForBit) {
  at::manual_seed(23);
  FieldOptions opaque = TinyField();
  opaque.density_bias = 3.0;
  RadianceField field(opaque);
  const Rays rays = GridRays(8);
  for (const double eps : {1e-4, 0.0}) {
    RenderOptions options = Options();
    options.prune.early_stop_eps = eps;
    const RenderOutput queried = Render(field, rays, options);  // autograd on: the queried path
    ASSERT_TRUE(queried.rgb.requires_grad());
    const RenderOutput reused = RenderNoGrad(field, rays, options);
    EXPECT_EQ(reused.num_samples, queried.num_samples);
    EXPECT_TRUE(at::equal(reused.rgb, queried.rgb.detach())) << "eps " << eps;
    EXPECT_TRUE(at::equal(reused.depth, queried.depth.detach())) << "eps " << eps;
    if (eps > 0) {
      EXPECT_LT(reused.num_samples, reused.num_marched_samples / 2);
    }
  }
}

TEST(Renderer, RandomBackgroundShowsThroughEmptySpaceOnly) {
  at::manual_seed(22);
  FieldOptions empty = TinyField();
  empty.density_bias = -30.0;  // sigma ~ 0: every ray sees the background
  RadianceField field(empty);
  Rays rays = GridRays(4);
  RenderOptions options = Options();
  options.random_background = true;
  RenderOutput a = RenderNoGrad(field, rays, options);
  RenderOutput b = RenderNoGrad(field, rays, options);
  EXPECT_GT((a.rgb - b.rgb).abs().max().item<double>(), 0.1);
  EXPECT_GE(a.rgb.min().item<double>(), 0.0);
  options.rays_per_background = 4;  // 16 rays: 4 groups of one colour each
  RenderOutput grouped = RenderNoGrad(field, rays, options);
  const at::Tensor groups = grouped.rgb.view({4, 4, 3});
  EXPECT_LT((groups - groups.select(1, 0).unsqueeze(1)).abs().max().item<double>(), 1e-6);
  EXPECT_GT((groups.select(1, 0) - groups.select(1, 0)[0]).abs().max().item<double>(), 0.05);
  options.rays_per_background = 1;
  EXPECT_LE(a.rgb.max().item<double>(), 1.0);
  options.random_background = false;
  options.background = {0.25, 0.5, 0.75};
  RenderOutput c = RenderNoGrad(field, rays, options);
  EXPECT_NEAR(c.rgb.select(1, 1).mean().item<double>(), 0.5, 1e-4);
}

}  // namespace
}  // namespace wsnerf
