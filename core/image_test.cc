#include "core/error.h"
#include "core/image.h"

#include <gtest/gtest.h>

namespace wsnerf {
namespace {

TEST(ImageTest, SrgbCurveMatchesStandardAtKnownPoints) {
  EXPECT_FLOAT_EQ(SrgbToLinear(0.0f), 0.0f);
  EXPECT_FLOAT_EQ(SrgbToLinear(1.0f), 1.0f);
  EXPECT_NEAR(SrgbToLinear(0.5f), 0.214041140f, 1e-6);
  EXPECT_NEAR(SrgbToLinear(0.04045f), 0.04045f / 12.92f, 1e-9);
  EXPECT_NEAR(LinearToSrgb(0.214041140f), 0.5f, 1e-6);
  EXPECT_NEAR(LinearToSrgb(0.0031308f), 0.0031308f * 12.92f, 1e-7);
}

TEST(ImageTest, TensorCurvesAgreeWithScalarAndRoundTrip) {
  at::Tensor x = at::linspace(0, 1, 1001, at::kFloat);
  at::Tensor lin = SrgbToLinear(x);
  for (int i = 0; i < 1001; i += 97) {
    EXPECT_NEAR(lin[i].item<float>(), SrgbToLinear(x[i].item<float>()), 1e-6);
  }
  EXPECT_LT((LinearToSrgb(lin) - x).abs().max().item<float>(), 1e-5);
  EXPECT_FALSE(at::isnan(LinearToSrgb(at::tensor({-0.5f, 0.0f}))).any().item<bool>());
}

TEST(ImageTest, ColorSpaceConversionsTrackTheTag) {
  Image srgb{at::full({2, 3, 3}, 0.5f), ColorSpace::kSrgb};
  Image lin = ToLinear(srgb);
  EXPECT_EQ(lin.color_space, ColorSpace::kLinear);
  EXPECT_NEAR(lin.data[0][0][0].item<float>(), 0.214041140f, 1e-6);
  Image back = ToSrgb(lin);
  EXPECT_EQ(back.color_space, ColorSpace::kSrgb);
  EXPECT_NEAR(back.data[1][2][2].item<float>(), 0.5f, 1e-6);
  EXPECT_EQ(ParseColorSpace("linear"), ColorSpace::kLinear);
  EXPECT_THROW(ParseColorSpace("rec2020"), UserError);
}

TEST(ImageTest, LayoutsAndQuantization) {
  at::Tensor hwc = at::rand({4, 5, 3});
  at::Tensor nchw = ToNchw(hwc);
  EXPECT_EQ(nchw.sizes(), (at::IntArrayRef{1, 3, 4, 5}));
  EXPECT_TRUE(at::equal(FromNchw(nchw), hwc));
  at::Tensor q = QuantizeTo8Bit(at::tensor({-0.1f, 0.5f, 0.50197f, 2.0f}));
  EXPECT_FLOAT_EQ(q[0].item<float>(), 0.0f);
  EXPECT_FLOAT_EQ(q[1].item<float>() * 255, 128.0f);  // round half away from zero (127.5)
  EXPECT_FLOAT_EQ(q[3].item<float>(), 1.0f);
}

}  // namespace
}  // namespace wsnerf
