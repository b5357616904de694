#include "networks/ssim_loss.h"

#include <gtest/gtest.h>

#include <cmath>
#include <tuple>

#include "core/error.h"
#include "metrics/ssim.h"

namespace wsnerf {
namespace {

at::TensorOptions Double() { return at::TensorOptions().dtype(at::kDouble); }

// A pair of related images (b mixes a with noise) so that SSIM is well below 1 (0.87-0.89).
std::pair<at::Tensor, at::Tensor> RandomPair(int64_t h, int64_t w, uint64_t seed) {
  at::Generator gen = at::detail::createCPUGenerator(seed);
  at::Tensor a = at::rand({h, w, 3}, gen, Double());
  at::Tensor b = (0.7 * a + 0.3 * at::rand({h, w, 3}, gen, Double())).clamp(0, 1);
  return {a, b};
}

TEST(SsimLossTest, MatchesMetricsSsimGaussOnWholeImages) {
  // SsimPatches with one patch = the whole image is the ssim_gauss metric (Gaussian 11/1.5,
  // population covariance, valid windows, mean over RGB). Measured difference in double:
  // <= 2.3e-16; the tolerance 1e-5 is the task's requirement.
  for (const auto& [h, w, seed] : {std::tuple<int, int, int>{16, 16, 1}, {20, 27, 2}, {11, 13, 3}}) {
    const auto [a, b] = RandomPair(h, w, seed);
    const double expected = Ssim(a, b, SsimConvention::kGauss);
    const double got = SsimPatches(a.unsqueeze(0), b.unsqueeze(0)).item<double>();
    EXPECT_NEAR(got, expected, 1e-5) << h << "x" << w;
    EXPECT_GT(expected, 0.2);
    EXPECT_LT(expected, 0.95);
    // float32 inputs (the trainer's patches): measured |diff| <= 6.7e-8 on these images.
    const double got_float =
        SsimPatches(a.to(at::kFloat).unsqueeze(0), b.to(at::kFloat).unsqueeze(0)).item<double>();
    EXPECT_NEAR(got_float, expected, 1e-5) << h << "x" << w;
  }
}

TEST(SsimLossTest, ConstantPatchesHandValue) {
  // Zero variances: SSIM = (2 mu_a mu_b + C1) / (mu_a^2 + mu_b^2 + C1) * C2 / C2.
  const at::Tensor a = at::full({1, 16, 16, 3}, 0.5, Double());
  const at::Tensor b = at::full({1, 16, 16, 3}, 0.25, Double());
  const double c1 = 1e-4;
  EXPECT_NEAR(SsimPatches(a, b).item<double>(), (0.25 + c1) / (0.3125 + c1), 1e-12);
  EXPECT_NEAR(SsimPatches(a, a).item<double>(), 1.0, 1e-12);
}

TEST(SsimLossTest, PatchesAreIndependent) {
  // The batch value is the mean of the per-patch values, and no window spans two patches: the
  // same pixels side by side as one 16x32 image give another value (measured gap 0.135).
  const auto [a1, b1] = RandomPair(16, 16, 4);
  at::Tensor a2 = at::full({16, 16, 3}, 0.9, Double());
  at::Tensor b2 = a2 * 0.5;
  const double s1 = SsimPatches(a1.unsqueeze(0), b1.unsqueeze(0)).item<double>();
  const double s2 = SsimPatches(a2.unsqueeze(0), b2.unsqueeze(0)).item<double>();
  const double batch = SsimPatches(at::stack({a1, a2}), at::stack({b1, b2})).item<double>();
  EXPECT_NEAR(batch, 0.5 * (s1 + s2), 1e-14);
  const double joined =
      SsimPatches(at::cat({a1, a2}, 1).unsqueeze(0), at::cat({b1, b2}, 1).unsqueeze(0))
          .item<double>();
  EXPECT_GT(std::abs(joined - batch), 0.01);
}

TEST(SsimLossTest, GradientMatchesFiniteDifferences) {
  // Two 12x12 patches: 2x2 valid windows each, so every pixel's gradient path is exercised
  // (rims included). Central differences with step 1e-6 in double; measured max |diff| 2.1e-10
  // against gradients up to 3.3e-2, hence the 1e-8 bound.
  at::Generator gen = at::detail::createCPUGenerator(5);
  const at::Tensor a0 = at::rand({2, 12, 12, 3}, gen, Double());
  const at::Tensor b = (0.6 * a0 + 0.4 * at::rand({2, 12, 12, 3}, gen, Double())).clamp(0, 1);
  at::Tensor a = a0.clone().requires_grad_(true);
  SsimPatches(a, b).backward();
  const at::Tensor grad = a.grad().reshape({-1});
  at::Tensor flat = a0.clone().reshape({-1});
  const double h = 1e-6;
  double max_diff = 0.0, max_grad = 0.0;
  for (int64_t i = 0; i < flat.numel(); ++i) {
    const double v = flat[i].item<double>();
    flat[i] = v + h;
    const double up = SsimPatches(flat.view(a0.sizes()), b).item<double>();
    flat[i] = v - h;
    const double down = SsimPatches(flat.view(a0.sizes()), b).item<double>();
    flat[i] = v;
    const double fd = (up - down) / (2 * h);
    max_diff = std::max(max_diff, std::abs(fd - grad[i].item<double>()));
    max_grad = std::max(max_grad, std::abs(fd));
  }
  EXPECT_LT(max_diff, 1e-8);
  EXPECT_GT(max_grad, 1e-4);  // the check is not vacuous
  // Gradient flows to the second argument too.
  at::Tensor b2 = b.clone().requires_grad_(true);
  SsimPatches(a0, b2).backward();
  EXPECT_GT(b2.grad().abs().max().item<double>(), 1e-4);
}

TEST(SsimLossTest, GradientIsZeroAtIdenticalPatches) {
  // SSIM has its maximum 1 at a == b.
  at::Generator gen = at::detail::createCPUGenerator(6);
  const at::Tensor b = at::rand({3, 16, 16, 3}, gen, Double());
  at::Tensor a = b.clone().requires_grad_(true);
  const at::Tensor s = SsimPatches(a, b);
  s.backward();
  EXPECT_NEAR(s.item<double>(), 1.0, 1e-14);
  EXPECT_LT(a.grad().abs().max().item<double>(), 1e-12);
}

TEST(SsimLossTest, GuideLossIsItsFormula) {
  const auto [a1, b1] = RandomPair(16, 16, 7);
  const auto [a2, b2] = RandomPair(16, 16, 8);
  const at::Tensor a = at::stack({a1, a2}), b = at::stack({b1, b2});
  const double l1 = (a - b).abs().mean().item<double>();
  const double ssim = SsimPatches(a, b).item<double>();
  EXPECT_NEAR(GuideLoss(a, b).item<double>(), 0.8 * l1 + 0.2 * (1.0 - ssim), 1e-14);
  GuideLossOptions l1_only;
  l1_only.ssim_weight = 0.0;
  EXPECT_NEAR(GuideLoss(a, b, l1_only).item<double>(), l1, 1e-14);
  EXPECT_NEAR(GuideLoss(a, a).item<double>(), 0.0, 1e-14);
  // Constant patches: L1 = 0.25, SSIM from the hand value above.
  const at::Tensor c = at::full({1, 16, 16, 3}, 0.5, Double());
  const at::Tensor d = at::full({1, 16, 16, 3}, 0.25, Double());
  const double hand = 0.8 * 0.25 + 0.2 * (1.0 - (0.25 + 1e-4) / (0.3125 + 1e-4));
  EXPECT_NEAR(GuideLoss(c, d).item<double>(), hand, 1e-12);
}

TEST(SsimLossTest, GuideLossWithScatterAveragesL1OverBothGroupsAndSsimOverThePatches) {
  const auto [a, b] = RandomPair(16, 16, 7);
  const at::Tensor pa = a.unsqueeze(0), pb = b.unsqueeze(0);
  // Three 2x2 scatter patches at a constant distance 0.5 from their targets.
  const at::Tensor sa = at::full({3, 2, 2, 3}, 0.75, Double());
  const at::Tensor sb = at::full({3, 2, 2, 3}, 0.25, Double());
  const double patch_l1_sum = (pa - pb).abs().sum().item<double>();
  const double l1 = (patch_l1_sum + 0.5 * sa.numel()) / static_cast<double>(pa.numel() + sa.numel());
  const double ssim = SsimPatches(pa, pb).item<double>();
  EXPECT_NEAR(GuideLossWithScatter(pa, pb, sa, sb).item<double>(), 0.8 * l1 + 0.2 * (1.0 - ssim),
              1e-14);
  // Scatter pixels that match their targets only dilute the patches' L1.
  EXPECT_LT(GuideLossWithScatter(pa, pb, sb, sb).item<double>(), GuideLoss(pa, pb).item<double>());
}

TEST(SsimLossTest, RejectsBadInput) {
  const at::Tensor small = at::zeros({1, 8, 8, 3});
  EXPECT_THROW(SsimPatches(small, small), UserError);  // 8x8 < 11x11 window
  SsimLossOptions seven;
  seven.window_size = 7;
  EXPECT_NO_THROW(SsimPatches(small, small, seven));
  SsimLossOptions even;
  even.window_size = 10;
  EXPECT_THROW(even.Check(), UserError);
  SsimLossOptions bad_sigma;
  bad_sigma.sigma = 0;
  EXPECT_THROW(bad_sigma.Check(), UserError);
  GuideLossOptions bad_weight;
  bad_weight.ssim_weight = 1.5;
  EXPECT_THROW(bad_weight.Check(), UserError);
}

}  // namespace
}  // namespace wsnerf
