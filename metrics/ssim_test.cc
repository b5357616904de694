#include "metrics/ssim.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "metrics/gray_ssim_reference_test.h"

namespace wsnerf {
namespace {

// Direct, unoptimised SSIM for a single channel: every window summed explicitly.
double BruteForceSsim(const at::Tensor& x2d, const at::Tensor& y2d, const SsimParams& p) {
  const int64_t h = x2d.size(0), w = x2d.size(1), r = p.window_size / 2;
  auto x = x2d.accessor<double, 2>();
  auto y = y2d.accessor<double, 2>();
  std::vector<double> k(p.window_size);
  double ks = 0;
  for (int i = 0; i < p.window_size; ++i) {
    const double d = i - r;
    k[i] = p.window == SsimParams::Window::kUniform ? 1.0 : std::exp(-d * d / (2 * p.sigma * p.sigma));
    ks += k[i];
  }
  for (double& v : k) v /= ks;
  // Padding applies to the values SSIM works on (after the value transform).
  auto at_ = [&](const decltype(x)& img, int64_t i, int64_t j) -> double {
    if (p.border == SsimParams::Border::kZeroSame && (i < 0 || j < 0 || i >= h || j >= w)) return 0;
    if (p.border == SsimParams::Border::kValid) {
      return p.value_scale * img[i][j] + p.value_offset;
    }
    if (p.border == SsimParams::Border::kReflectSame) {  // reflect-101
      if (i < 0) i = -i;
      if (j < 0) j = -j;
      if (i >= h) i = 2 * (h - 1) - i;
      if (j >= w) j = 2 * (w - 1) - j;
    }
    return p.value_scale * img[i][j] + p.value_offset;
  };
  const double np = static_cast<double>(p.window_size) * p.window_size;
  const double cn = p.sample_covariance ? np / (np - 1) : 1.0;
  const double c1 = std::pow(p.k1 * p.data_range, 2), c2 = std::pow(p.k2 * p.data_range, 2);
  const int64_t lo = p.border == SsimParams::Border::kValid ? r : 0;
  double sum = 0;
  int64_t n = 0;
  for (int64_t i = lo; i < h - lo; ++i) {
    for (int64_t j = lo; j < w - lo; ++j) {
      double mx = 0, my = 0, mxx = 0, myy = 0, mxy = 0;
      for (int a = -r; a <= r; ++a) {
        for (int b = -r; b <= r; ++b) {
          const double wt = k[a + r] * k[b + r];
          const double xv = at_(x, i + a, j + b);
          const double yv = at_(y, i + a, j + b);
          mx += wt * xv; my += wt * yv; mxx += wt * xv * xv; myy += wt * yv * yv; mxy += wt * xv * yv;
        }
      }
      const double vx = cn * (mxx - mx * mx), vy = cn * (myy - my * my), vxy = cn * (mxy - mx * my);
      sum += (2 * mx * my + c1) * (2 * vxy + c2) / ((mx * mx + my * my + c1) * (vx + vy + c2));
      ++n;
    }
  }
  return sum / n;
}

TEST(Ssim, IdenticalImagesGiveOne) {
  const at::Tensor a = at::rand({20, 24, 3});
  for (auto c : {SsimConvention::kDeblurNerf, SsimConvention::kGauss, SsimConvention::kMatlab}) {
    EXPECT_NEAR(Ssim(a, a, c), 1.0, 1e-12) << SsimConventionName(c);
  }
}

TEST(Ssim, ConstantImagesReduceToLuminanceTerm) {
  const double a = 0.3, b = 0.7;
  const at::Tensor x = at::full({16, 16, 3}, a, at::kDouble);
  const at::Tensor y = at::full({16, 16, 3}, b, at::kDouble);
  const double c1 = 1e-4;  // (0.01 * 1)^2
  EXPECT_NEAR(Ssim(x, y, SsimConvention::kGauss), (2 * a * b + c1) / (a * a + b * b + c1), 1e-12);
  // Deblur-NeRF: values mapped to [-1,1], C1 = (0.01 * 2)^2.
  const double a2 = 2 * a - 1, b2 = 2 * b - 1, c1d = 4e-4;
  EXPECT_NEAR(Ssim(x, y, SsimConvention::kDeblurNerf),
              (2 * a2 * b2 + c1d) / (a2 * a2 + b2 * b2 + c1d), 1e-12);
}

TEST(Ssim, MatchesBruteForceForEveryBorderAndWindow) {
  at::manual_seed(3);
  const at::Tensor x = at::rand({19, 23, 1}, at::kDouble);
  const at::Tensor y = (x + 0.2 * at::rand({19, 23, 1}, at::kDouble)).clamp(0, 1);
  for (auto window : {SsimParams::Window::kUniform, SsimParams::Window::kGaussian}) {
    for (auto border : {SsimParams::Border::kValid, SsimParams::Border::kReflectSame,
                        SsimParams::Border::kZeroSame}) {
      SsimParams p;
      p.window = window;
      p.window_size = window == SsimParams::Window::kUniform ? 7 : 11;
      p.border = border;
      p.sample_covariance = window == SsimParams::Window::kUniform;
      p.value_scale = 2.0;
      p.value_offset = -1.0;
      p.data_range = 2.0;
      const double fast = Ssim(x, y, p);
      const double slow = BruteForceSsim(x.select(2, 0), y.select(2, 0), p);
      EXPECT_NEAR(fast, slow, 1e-12) << static_cast<int>(window) << " " << static_cast<int>(border);
    }
  }
}

// ssim_matlab against the direct reference of gray_ssim_reference_test.h (MATLAB ssim_index.m's
// definitions summed per window, sharing no code with ssim.cc), on a colour image so that the
// rgb2gray weights and both roundings matter. The calibration test checks the same reference
// against pyiqa's numbers.
TEST(Ssim, MatlabConventionMatchesADirectReference) {
  at::manual_seed(4);
  const at::Tensor g = at::rand({24, 29, 3}, at::kDouble);
  const at::Tensor h = (g + 0.15 * at::randn({24, 29, 3}, at::kDouble)).clamp(0, 1);
  const double want = testing::ReferenceGraySsim(g, h, testing::MatlabSsimIndex());
  EXPECT_NEAR(Ssim(g, h, SsimConvention::kMatlab), want, 1e-12);
  // A gray image (R = G = B) maps to round(255 x) because the rgb2gray weights sum to 1.
  const at::Tensor g1 = g.select(2, 0).unsqueeze(2), h1 = h.select(2, 0).unsqueeze(2);
  EXPECT_NEAR(Ssim(g1.repeat({1, 1, 3}), h1.repeat({1, 1, 3}), SsimConvention::kMatlab),
              testing::ReferenceGraySsim(g1, h1, testing::MatlabSsimIndex()), 1e-12);
}

TEST(Ssim, RejectsBadInput) {
  EXPECT_THROW(Ssim(at::rand({6, 20, 3}), at::rand({6, 20, 3}), SsimConvention::kDeblurNerf),
               UserError);  // 6 < 7
  EXPECT_THROW(Ssim(at::rand({20, 20, 3}), at::rand({20, 21, 3}), SsimConvention::kGauss),
               UserError);
  EXPECT_THROW(ParseSsimConvention("ssim_bogus"), UserError);
  SsimParams p;
  p.window_size = 4;
  EXPECT_THROW(p.Check(), UserError);
}

}  // namespace
}  // namespace wsnerf
