#include "metrics/psnr.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"

namespace wsnerf {
namespace {

TEST(Psnr, ConstantOffsetGivesTwentyDecibels) {
  const at::Tensor a = at::full({8, 6, 3}, 0.5, at::kFloat);
  const at::Tensor b = at::full({8, 6, 3}, 0.6, at::kFloat);  // MSE 0.01 -> 20 dB
  EXPECT_NEAR(Psnr(a, b), 20.0, 1e-5);
  EXPECT_NEAR(Psnr(a, b, 2.0), 20.0 + 20.0 * std::log10(2.0), 1e-5);
}

TEST(Psnr, ChannelMeanDiffersFromPooled) {
  at::Tensor a = at::zeros({4, 4, 3}, at::kDouble);
  at::Tensor b = a.clone();
  b.select(2, 0).fill_(0.1);    // 20 dB
  b.select(2, 1).fill_(0.01);   // 40 dB
  b.select(2, 2).fill_(0.001);  // 60 dB
  EXPECT_NEAR(PsnrChannelMean(a, b), 40.0, 1e-9);
  const double pooled_mse = (0.01 + 1e-4 + 1e-6) / 3.0;
  EXPECT_NEAR(Psnr(a, b), 10.0 * std::log10(1.0 / pooled_mse), 1e-9);
}

TEST(Psnr, IdenticalImagesAreInfinite) {
  const at::Tensor a = at::rand({5, 5, 3});
  EXPECT_TRUE(std::isinf(Psnr(a, a)));
}

TEST(Psnr, RejectsMismatchedShapes) {
  EXPECT_THROW(Psnr(at::zeros({4, 4, 3}), at::zeros({4, 5, 3})), UserError);
  EXPECT_THROW(PsnrChannelMean(at::zeros({4, 4}), at::zeros({4, 4})), UserError);
}

TEST(Psnr, RejectsNonFinite) {
  at::Tensor a = at::zeros({4, 4, 3});
  at::Tensor b = a.clone();
  b[0][0][0] = std::nan("");
  EXPECT_THROW(Psnr(a, b), UserError);
}

}  // namespace
}  // namespace wsnerf
