#include "metrics/arniqa.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/testing.h"

namespace wsnerf {
namespace {

const std::string kTestData = std::string(WSNERF_SOURCE_DIR) + "/metrics/testdata/";

TEST(ArniqaDownscale, BilinearHalfIsTheTwoByTwoMean) {
  // 5x7 (odd sides): floor(H/2) x floor(W/2), pixels 2i and 2i+1 averaged on each axis.
  const at::Tensor img = at::arange(5 * 7 * 3, at::kFloat).view({5, 7, 3});
  const at::Tensor half = ArniqaDownscaleImage(img, ArniqaDownscale::kBilinear);
  ASSERT_EQ(half.sizes(), at::IntArrayRef({2, 3, 3}));
  for (int y = 0; y < 2; ++y) {
    for (int x = 0; x < 3; ++x) {
      for (int c = 0; c < 3; ++c) {
        const float expected = 0.25f * (img[2 * y][2 * x][c] + img[2 * y][2 * x + 1][c] +
                                        img[2 * y + 1][2 * x][c] + img[2 * y + 1][2 * x + 1][c])
                                           .item<float>();
        EXPECT_FLOAT_EQ(half[y][x][c].item<float>(), expected);
      }
    }
  }
}

TEST(ArniqaDownscale, BicubicKeepsConstantsAndRampsInside) {
  const at::Tensor c = at::full({9, 12, 3}, 0.4f);
  const at::Tensor half = ArniqaDownscaleImage(c, ArniqaDownscale::kBicubic);
  ASSERT_EQ(half.sizes(), at::IntArrayRef({4, 6, 3}));
  EXPECT_NEAR((half - 0.4).abs().max().item<double>(), 0.0, 1e-6);
  // A horizontal ramp: PIL centres output pixel i at (i + 0.5) * 2 in input coordinates, so the
  // interior output equals the input ramp value there (x + 0.5 sampled at 2i + 1 - 0.5).
  at::Tensor ramp = at::arange(40, at::kFloat).view({1, 40, 1}).repeat({4, 1, 3});
  const at::Tensor r = ArniqaDownscaleImage(ramp, ArniqaDownscale::kBicubic);
  for (int i = 3; i < 16; ++i) EXPECT_NEAR(r[1][i][0].item<float>(), 2.0 * i + 0.5, 1e-4) << i;
}

TEST(ArniqaRegressor, ValidatesFields) {
  const std::string dir = testing::MakeTempDir("arniqa_reg");
  WriteJsonFile(dir + "/a.regressor.json",
                Json{{"format", "wsnerf-arniqa-regressor"}, {"feature_dim", 2},
                     {"weights", {1, 2, 3}}, {"bias", 0}, {"score_range", {1, 100}}});
  try {
    ReadArniqaRegressor(dir + "/a.regressor.json");
    FAIL() << "expected an error";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("weights"), std::string::npos) << e.what();
  }
  WriteJsonFile(dir + "/b.regressor.json", Json{{"format", "other"}});
  EXPECT_THROW(ReadArniqaRegressor(dir + "/b.regressor.json"), FileError);
  EXPECT_EQ(ArniqaRegressorPathFor("/m/arniqa_koniq.onnx"), "/m/arniqa_koniq.regressor.json");
  EXPECT_THROW(ParseArniqaDownscale("nearest"), UserError);
}

TEST(Arniqa, MissingOrBrokenOnnxIsAFileError) {
  const std::string reg = kTestData + "arniqa_fixture.regressor.json";
  EXPECT_THROW(Arniqa::FromFiles("/nonexistent.onnx", reg), FileError);
  const std::string dir = testing::MakeTempDir("arniqa_bad");
  WriteJsonFile(dir + "/junk.onnx", Json{{"not", "onnx"}});
  EXPECT_THROW(Arniqa::FromFiles(dir + "/junk.onnx", reg), FileError);
}

TEST(Arniqa, IdentityNodeLimitationIsExplained) {
  // identity_node.onnx has an Identity aliasing an initializer: OpenCV 4.6 rejects it.
  try {
    Arniqa::FromFiles(kTestData + "identity_node.onnx", kTestData + "arniqa_fixture.regressor.json");
    FAIL() << "OpenCV accepted an Identity node: the limitation may be gone, update arniqa.h";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("export_weights.py"), std::string::npos) << e.what();
  }
}

TEST(Arniqa, FixtureRunsAndRejectsTinyImages) {
  const Arniqa a = Arniqa::FromFiles(kTestData + "arniqa_fixture.onnx",
                                     kTestData + "arniqa_fixture.regressor.json");
  EXPECT_EQ(a.regressor().feature_dim, 32);
  const double s = a.Score(at::rand({64, 80, 3}));
  EXPECT_TRUE(std::isfinite(s));
  EXPECT_THROW(a.Score(at::rand({16, 80, 3})), UserError);
  EXPECT_EQ(a.Record()["downscale"], "bilinear");
  EXPECT_TRUE(a.Record()["onnx"].contains("sha256"));
}

}  // namespace
}  // namespace wsnerf
