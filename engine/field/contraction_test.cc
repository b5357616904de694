#include "engine/field/contraction.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace wsnerf {
namespace {

TEST(Contraction, MipNerf360MapsBoxLinearlyAndInfinityToFaces) {
  ContractionOptions o;
  o.center = {1, 2, 3};
  o.half_extent = {2, 2, 4};
  at::Tensor x = at::tensor({1.0, 2.0, 3.0,   // centre
                             3.0, 2.0, 3.0,   // box face in x
                             1e6, 2.0, 3.0},  // far away
                            at::kDouble)
                     .view({3, 3});
  at::Tensor u = Contract(x, o);
  EXPECT_NEAR(u[0][0].item<double>(), 0.5, 1e-12);
  EXPECT_NEAR(u[1][0].item<double>(), 0.75, 1e-12);
  EXPECT_NEAR(u[2][0].item<double>(), 1.0, 1e-6);
  EXPECT_NEAR(u[2][1].item<double>(), 0.5, 1e-6);
  EXPECT_LE(u.max().item<double>(), 1.0);
}

TEST(Contraction, ScalarKernelMatchesTensorVersion) {
  at::manual_seed(9);
  for (ContractionType type : {ContractionType::kAabb, ContractionType::kMipNerf360}) {
    ContractionOptions o;
    o.type = type;
    o.center = {0.1, -0.2, 0.3};
    o.half_extent = {0.5, 0.7, 0.9};
    at::Tensor x = at::randn({200, 3}) * 3;
    at::Tensor u = Contract(x, o);
    const double c[3] = {o.center[0], o.center[1], o.center[2]};
    const double h[3] = {o.half_extent[0], o.half_extent[1], o.half_extent[2]};
    for (int64_t i = 0; i < 200; ++i) {
      float p[3] = {x[i][0].item<float>(), x[i][1].item<float>(), x[i][2].item<float>()};
      float v[3];
      ContractPoint(p, o.Type(), c, h, v);
      for (int d = 0; d < 3; ++d) EXPECT_EQ(v[d], u[i][d].item<float>()) << ContractionTypeName(type) << " " << i;
    }
  }
}

TEST(Contraction, GradientIsFiniteEverywhere) {
  ContractionOptions o;
  at::Tensor x = at::tensor({0.0, 0.0, 0.0, 5.0, -1.0, 0.5}, at::kDouble).view({2, 3});
  x.requires_grad_(true);
  Contract(x, o).sum().backward();
  EXPECT_TRUE(at::isfinite(x.grad()).all().item<bool>());
  EXPECT_NEAR(x.grad()[0][0].item<double>(), 0.25, 1e-12);
}

TEST(Contraction, CheckRejectsBadOptions) {
  ContractionOptions o;
  EXPECT_THROW(ParseContractionType("ndc"), UserError);
  EXPECT_EQ(ParseContractionType(ContractionTypeName(ContractionType::kAabb)), ContractionType::kAabb);
  o.half_extent[1] = 0;
  EXPECT_THROW(o.Check(), UserError);
}

}  // namespace
}  // namespace wsnerf
