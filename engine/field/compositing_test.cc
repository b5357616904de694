#include "engine/field/compositing.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>
#include <torch/csrc/autograd/autograd.h>

#include <cmath>

namespace wsnerf {
namespace {

struct Packed {
  at::Tensor sigma, rgb, t, dt, ray_indices, ray_offsets;
};

// counts per ray (zeros allowed), random positive inputs.
Packed MakePacked(const std::vector<int64_t>& counts, at::ScalarType dtype) {
  Packed p;
  std::vector<int64_t> idx, off = {0};
  for (size_t r = 0; r < counts.size(); ++r) {
    for (int64_t i = 0; i < counts[r]; ++i) idx.push_back(int64_t(r));
    off.push_back(off.back() + counts[r]);
  }
  const int64_t m = int64_t(idx.size());
  p.ray_indices = at::tensor(idx, at::kLong);
  p.ray_offsets = at::tensor(off, at::kLong);
  p.sigma = at::rand({m}, dtype) * 5;
  p.rgb = at::rand({m, 3}, dtype);
  p.dt = at::rand({m}, dtype) * 0.2 + 0.05;
  p.t = at::rand({m}, dtype) + 1;
  return p;
}

TEST(Compositing, SingleSampleClosedForm) {
  at::Tensor sigma = at::tensor({2.0}, at::kDouble), dt = at::tensor({0.5}, at::kDouble);
  at::Tensor rgb = at::tensor({0.2, 0.4, 0.6}, at::kDouble).view({1, 3});
  at::Tensor t = at::tensor({3.0}, at::kDouble);
  at::Tensor off = at::tensor({0, 1}, at::kLong);
  CompositeOutput out = Composite(sigma, rgb, t, dt, off);
  const double alpha = 1 - std::exp(-1.0);
  EXPECT_NEAR(out.accumulation.item<double>(), alpha, 1e-12);
  EXPECT_NEAR(out.depth.item<double>(), 3 * alpha, 1e-12);
  EXPECT_NEAR(out.rgb[0][2].item<double>(), 0.6 * alpha, 1e-12);
}

TEST(Compositing, FusedMatchesReference) {
  at::manual_seed(4);
  for (auto dtype : {at::kFloat, at::kDouble}) {
    Packed p = MakePacked({3, 0, 10, 1, 25, 0, 7}, dtype);
    std::vector<at::Tensor> a = {p.sigma.clone().requires_grad_(true), p.rgb.clone().requires_grad_(true),
                                 p.t.clone().requires_grad_(true), p.dt.clone().requires_grad_(true)};
    std::vector<at::Tensor> b = {p.sigma.clone().requires_grad_(true), p.rgb.clone().requires_grad_(true),
                                 p.t.clone().requires_grad_(true), p.dt.clone().requires_grad_(true)};
    CompositeOutput fa = Composite(a[0], a[1], a[2], a[3], p.ray_offsets);
    CompositeOutput fb = CompositeReference(b[0], b[1], b[2], b[3], p.ray_indices, p.ray_offsets);
    const double tol = dtype == at::kFloat ? 1e-5 : 1e-12;
    EXPECT_TRUE(at::allclose(fa.rgb, fb.rgb, tol, tol));
    EXPECT_TRUE(at::allclose(fa.depth, fb.depth, tol, tol));
    EXPECT_TRUE(at::allclose(fa.accumulation, fb.accumulation, tol, tol));
    EXPECT_TRUE(at::allclose(fa.weights, fb.weights, tol, tol));
    const int64_t r = p.ray_offsets.size(0) - 1;
    at::Tensor g_rgb = at::randn({r, 3}, dtype), g_d = at::randn({r}, dtype), g_a = at::randn({r}, dtype);
    auto loss = [&](const CompositeOutput& o) {
      return (o.rgb * g_rgb).sum() + (o.depth * g_d).sum() + (o.accumulation * g_a).sum();
    };
    loss(fa).backward();
    loss(fb).backward();
    for (int k = 0; k < 4; ++k) {
      EXPECT_TRUE(at::allclose(a[k].grad(), b[k].grad(), 10 * tol, 10 * tol))
          << "input " << k << " max diff " << (a[k].grad() - b[k].grad()).abs().max();
    }
  }
}

TEST(Compositing, GradcheckDouble) {
  at::manual_seed(5);
  Packed p = MakePacked({4, 6, 0, 2}, at::kDouble);
  std::vector<at::Tensor> in = {p.sigma, p.rgb, p.t, p.dt};
  const int64_t r = 4;
  at::Tensor g_rgb = at::randn({r, 3}, at::kDouble), g_d = at::randn({r}, at::kDouble),
             g_a = at::randn({r}, at::kDouble);
  auto f = [&](const std::vector<at::Tensor>& x) {
    CompositeOutput o = Composite(x[0], x[1], x[2], x[3], p.ray_offsets);
    return (o.rgb * g_rgb).sum() + (o.depth * g_d).sum() + (o.accumulation * g_a).sum();
  };
  std::vector<at::Tensor> vars;
  for (auto& t : in) vars.push_back(t.clone().requires_grad_(true));
  auto grads = torch::autograd::grad({f(vars)}, vars);
  const double eps = 1e-6;
  for (int k = 0; k < 4; ++k) {
    for (int64_t i = 0; i < in[k].numel(); ++i) {
      std::vector<at::Tensor> xp = in, xm = in;
      xp[k] = in[k].clone();
      xm[k] = in[k].clone();
      xp[k].view(-1)[i] += eps;
      xm[k].view(-1)[i] -= eps;
      const double fd = (f(xp).item<double>() - f(xm).item<double>()) / (2 * eps);
      EXPECT_NEAR(grads[k].view(-1)[i].item<double>(), fd, 1e-7) << "input " << k << " i " << i;
    }
  }
}

TEST(Compositing, ThreadCountsGiveIdenticalResults) {
  at::manual_seed(20);
  std::vector<int64_t> counts;
  for (int r = 0; r < 3000; ++r) counts.push_back(r % 17);
  Packed p = MakePacked(counts, at::kFloat);
  const int saved = at::get_num_threads();
  std::vector<at::Tensor> rgb, gs;
  for (int threads : {1, 2}) {
    at::set_num_threads(threads);
    at::Tensor s = p.sigma.clone().requires_grad_(true);
    CompositeOutput o = Composite(s, p.rgb, p.t, p.dt, p.ray_offsets);
    o.rgb.sum().backward();
    rgb.push_back(o.rgb.detach());
    gs.push_back(s.grad());
  }
  at::set_num_threads(saved);
  EXPECT_TRUE(at::equal(rgb[0], rgb[1]));
  EXPECT_TRUE(at::equal(gs[0], gs[1]));
}

TEST(Compositing, EmptyInput) {
  at::Tensor e = at::zeros({0});
  CompositeOutput o = Composite(e, at::zeros({0, 3}), e, e, at::zeros({3}, at::kLong));
  EXPECT_EQ(o.rgb.size(0), 2);
  EXPECT_EQ(o.accumulation.abs().sum().item<double>(), 0.0);
}

}  // namespace
}  // namespace wsnerf
