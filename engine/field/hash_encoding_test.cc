#include "engine/field/hash_encoding.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>
#include <torch/csrc/autograd/autograd.h>

#include "core/error.h"

#include <mutex>
#include <set>
#include <thread>
#include <vector>

namespace wsnerf {
namespace {

HashEncodingOptions TinyOptions() {
  HashEncodingOptions o;
  o.num_levels = 4;
  o.features_per_level = 2;
  o.log2_table_size = 8;  // 256 entries: levels 0-1 dense, 2-3 hashed
  o.base_resolution = 3;
  o.max_resolution = 16;
  return o;
}

TEST(HashEncoding, LayoutMatchesTcnnTable) {
  // notes/architectures.md 5: L=16, F=2, T=2^19, Nmin=16, b = 2048/16 ^ (1/15).
  HashEncodingOptions o;
  o.max_resolution = 2048;
  const HashGridLayout layout = MakeHashGridLayout(o);
  const std::vector<int64_t> expected = {16,  23,  31,  43,  59,   81,   112,  154,
                                         213, 295, 407, 562, 777, 1073, 1483, 2048};
  EXPECT_EQ(layout.resolutions, expected);
  for (int l = 0; l < 16; ++l) EXPECT_EQ(layout.hashed[l], l >= 5) << "level " << l;
  EXPECT_EQ(layout.TotalEntries(), 6098120);
}

TEST(HashEncoding, OptionsCheckRejectsBadValues) {
  HashEncodingOptions o;
  o.features_per_level = 3;
  EXPECT_THROW(o.Check(), UserError);
  o = HashEncodingOptions();
  o.max_resolution = 4;
  EXPECT_THROW(o.Check(), UserError);
}

TEST(HashEncoding, SingleEntryTableGivesTrilinearWeight) {
  // Only the dense corner (0,0,0) of level 0 is non-zero: the output at x is its trilinear
  // weight prod (1 - w_d) with p = x*scale + 0.5 (tcnn's offset).
  HashEncodingOptions o = TinyOptions();
  o.num_levels = 1;
  o.features_per_level = 1;
  const HashGridLayout layout = MakeHashGridLayout(o);
  ASSERT_FALSE(layout.hashed[0]);
  at::Tensor table = at::zeros({layout.TotalEntries(), 1}, at::kDouble);
  table[0][0] = 1.0;
  at::Tensor x = at::tensor({0.1, 0.2, 0.05}, at::kDouble).view({1, 3});
  const double s = layout.scales[0];
  double expected = 1;
  for (double v : {0.1, 0.2, 0.05}) {
    const double p = v * s + 0.5;
    ASSERT_LT(p, 1.0);
    expected *= 1 - p;  // floor(p) = 0, w = p
  }
  EXPECT_NEAR(HashEncode(x, table, layout).item<double>(), expected, 1e-12);
  EXPECT_NEAR(HashEncodeReference(x, table, layout).item<double>(), expected, 1e-12);
}

TEST(HashEncoding, FusedMatchesReferenceValuesAndGradients) {
  at::manual_seed(1);
  for (int features : {1, 2, 4}) {
    HashEncodingOptions o = TinyOptions();
    o.features_per_level = features;
    const HashGridLayout layout = MakeHashGridLayout(o);
    at::Tensor table = at::randn({layout.TotalEntries(), features}, at::kFloat);
    at::Tensor x = at::rand({500, 3}, at::kFloat) * 1.2 - 0.1;  // some outside [0,1]: clamped
    at::Tensor t1 = table.clone().requires_grad_(true), x1 = x.clone().requires_grad_(true);
    at::Tensor t2 = table.clone().requires_grad_(true), x2 = x.clone().requires_grad_(true);
    at::Tensor y1 = HashEncode(x1, t1, layout);
    at::Tensor y2 = HashEncodeReference(x2, t2, layout);
    ASSERT_EQ(y1.sizes(), y2.sizes());
    EXPECT_TRUE(at::allclose(y1, y2, 1e-5, 1e-5)) << (y1 - y2).abs().max();
    at::Tensor g = at::randn_like(y1);
    (y1 * g).sum().backward();
    (y2 * g).sum().backward();
    EXPECT_TRUE(at::allclose(t1.grad(), t2.grad(), 1e-4, 1e-4))
        << (t1.grad() - t2.grad()).abs().max();
    EXPECT_TRUE(at::allclose(x1.grad(), x2.grad(), 1e-3, 1e-3))
        << (x1.grad() - x2.grad()).abs().max();
    EXPECT_GT(x1.grad().abs().sum().item<double>(), 0);
  }
}

// Central finite differences in double for both inputs.
TEST(HashEncoding, GradcheckDouble) {
  at::manual_seed(2);
  const HashGridLayout layout = MakeHashGridLayout(TinyOptions());
  at::Tensor table = at::randn({layout.TotalEntries(), 2}, at::kDouble).requires_grad_(true);
  at::Tensor x = (at::rand({6, 3}, at::kDouble) * 0.9 + 0.05).requires_grad_(true);
  at::Tensor g = at::randn({6, 8}, at::kDouble);
  auto f = [&](const at::Tensor& xx, const at::Tensor& tt) {
    return (HashEncode(xx, tt, layout) * g).sum();
  };
  auto grads = torch::autograd::grad({f(x, table)}, {x, table});
  const double eps = 1e-6;
  at::Tensor xd = x.detach().clone();
  for (int64_t i = 0; i < xd.numel(); ++i) {
    at::Tensor xp = xd.clone(), xm = xd.clone();
    xp.view(-1)[i] += eps;
    xm.view(-1)[i] -= eps;
    const double fd = (f(xp, table.detach()).item<double>() - f(xm, table.detach()).item<double>()) /
                      (2 * eps);
    EXPECT_NEAR(grads[0].view(-1)[i].item<double>(), fd, 1e-6 * std::max(1.0, std::abs(fd)))
        << "position " << i;
  }
  at::Tensor td = table.detach().clone();
  for (int64_t i = 0; i < td.numel(); i += 7) {
    at::Tensor tp = td.clone(), tm = td.clone();
    tp.view(-1)[i] += eps;
    tm.view(-1)[i] -= eps;
    const double fd = (f(xd, tp).item<double>() - f(xd, tm).item<double>()) / (2 * eps);
    EXPECT_NEAR(grads[1].view(-1)[i].item<double>(), fd, 1e-7) << "table entry " << i;
  }
}

TEST(HashEncoding, DeterministicForFixedThreadCount) {
  at::manual_seed(3);
  HashEncodingOptions o = TinyOptions();
  o.log2_table_size = 10;
  const HashGridLayout layout = MakeHashGridLayout(o);
  at::Tensor table = at::randn({layout.TotalEntries(), 2});
  at::Tensor x = at::rand({20000, 3});
  at::Tensor g = at::randn({20000, 8});
  const int threads = at::get_num_threads();
  std::vector<at::Tensor> results;
  for (int run = 0; run < 2; ++run) {
    at::Tensor t = table.clone().requires_grad_(true), xx = x.clone().requires_grad_(true);
    (HashEncode(xx, t, layout) * g).sum().backward();
    results.push_back(t.grad());
    results.push_back(xx.grad());
  }
  EXPECT_TRUE(at::equal(results[0], results[2]));
  EXPECT_TRUE(at::equal(results[1], results[3]));
  EXPECT_EQ(at::get_num_threads(), threads);
}

// at::parallel_for is an inline template that runs serially unless this code is compiled with
// OpenMP (cmake/WsnerfDependencies.cmake); every fused kernel relies on it being parallel.
TEST(HashEncoding, ParallelForUsesSeveralThreads) {
  if (std::thread::hardware_concurrency() < 2) GTEST_SKIP() << "one core";
  const int saved = at::get_num_threads();
  at::set_num_threads(2);
  std::mutex mutex;
  std::set<int> threads;
  at::parallel_for(0, 1 << 16, 1, [&](int64_t, int64_t) {
    std::lock_guard<std::mutex> lock(mutex);
    threads.insert(at::get_thread_num());
  });
  at::set_num_threads(saved);
  EXPECT_EQ(threads.size(), 2u) << at::get_parallel_info();
}

// The multi-threaded paths (points split for the forward; levels split for the backward, the
// position gradient's levels added in level order from per-level slabs) give the bits of the
// single-threaded pass. Issue 14: the position gradient used to be a sum of per-thread partial
// sums (~1 ulp apart between thread counts), which moved bad-nerf's pose gradients and metrics.
TEST(HashEncoding, ThreadCountsAgree) {
  at::manual_seed(19);
  HashEncodingOptions o = TinyOptions();
  o.num_levels = 5;  // not a multiple of the thread counts below
  const HashGridLayout layout = MakeHashGridLayout(o);
  at::Tensor table = at::randn({layout.TotalEntries(), 2});
  at::Tensor x = at::rand({30000, 3});
  at::Tensor g = at::randn({30000, 10});
  const int saved = at::get_num_threads();
  std::vector<at::Tensor> y, gt, gx;
  for (int threads : {1, 2, 3}) {
    at::set_num_threads(threads);
    at::Tensor t = table.clone().requires_grad_(true), xx = x.clone().requires_grad_(true);
    at::Tensor out = HashEncode(xx, t, layout);
    (out * g).sum().backward();
    y.push_back(out.detach());
    gt.push_back(t.grad());
    gx.push_back(xx.grad());
  }
  at::set_num_threads(saved);
  for (int k = 1; k < 3; ++k) {
    // Bits (a signed zero included), not only values.
    auto bits = [](const at::Tensor& t) { return t.view(at::kInt); };
    EXPECT_TRUE(at::equal(bits(y[0]), bits(y[k])));    // forward: each row written by one thread
    EXPECT_TRUE(at::equal(bits(gt[0]), bits(gt[k])));  // table rows: each level owned by one chunk
    EXPECT_TRUE(at::equal(bits(gx[0]), bits(gx[k])))   // each point's levels added in level order
        << "threads " << k + 1 << ": max |difference| "
        << (gx[0] - gx[k]).abs().max().item<double>();
  }
}

TEST(HashEncoding, OutsideUnitCubeHasZeroPositionGradient) {
  const HashGridLayout layout = MakeHashGridLayout(TinyOptions());
  at::Tensor table = at::randn({layout.TotalEntries(), 2}, at::kDouble);
  at::Tensor x = at::tensor({-0.5, 0.3, 1.5}, at::kDouble).view({1, 3}).requires_grad_(true);
  HashEncode(x, table, layout).sum().backward();
  EXPECT_EQ(x.grad()[0][0].item<double>(), 0.0);
  EXPECT_NE(x.grad()[0][1].item<double>(), 0.0);
  EXPECT_EQ(x.grad()[0][2].item<double>(), 0.0);
}

TEST(HashEncoding, EmptyBatch) {
  const HashGridLayout layout = MakeHashGridLayout(TinyOptions());
  at::Tensor table = at::randn({layout.TotalEntries(), 2}).requires_grad_(true);
  at::Tensor x = at::zeros({0, 3}).requires_grad_(true);
  at::Tensor y = HashEncode(x, table, layout);
  EXPECT_EQ(y.size(0), 0);
  y.sum().backward();
  EXPECT_EQ(table.grad().abs().sum().item<double>(), 0.0);
}

}  // namespace
}  // namespace wsnerf
