#include "engine/field/sh_encoding.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace wsnerf {
namespace {

// Real SH are orthonormal on the sphere: E[Y_i Y_j] over uniform directions = delta_ij / (4 pi).
TEST(SphericalHarmonics, OrthonormalOnTheSphere) {
  at::manual_seed(8);
  at::Tensor d = at::randn({400000, 3}, at::kDouble);
  d = d / d.norm(2, 1, true);
  at::Tensor y = SphericalHarmonics(d, 4);
  ASSERT_EQ(y.size(1), 16);
  at::Tensor gram = y.t().mm(y) / double(d.size(0)) * (4 * M_PI);
  at::Tensor eye = at::eye(16, at::kDouble);
  EXPECT_LT((gram - eye).abs().max().item<double>(), 0.03);
}

TEST(SphericalHarmonics, KnownValuesAndDegrees) {
  at::Tensor z = at::tensor({0.0, 0.0, 1.0}, at::kDouble).view({1, 3});
  at::Tensor y = SphericalHarmonics(z, 4);
  EXPECT_NEAR(y[0][0].item<double>(), 0.28209479177387814, 1e-15);
  EXPECT_NEAR(y[0][2].item<double>(), 0.48860251190291987, 1e-15);
  EXPECT_NEAR(y[0][6].item<double>(), 0.94617469575755997 - 0.31539156525251999, 1e-15);
  EXPECT_NEAR(y[0][12].item<double>(), 0.3731763325901154 * 2, 1e-15);
  for (int deg = 1; deg <= 4; ++deg) EXPECT_EQ(SphericalHarmonics(z, deg).size(1), deg * deg);
  EXPECT_THROW(SphericalHarmonics(z, 5), UserError);
}

}  // namespace
}  // namespace wsnerf
