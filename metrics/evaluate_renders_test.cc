#include "metrics/evaluate_renders.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/error.h"
#include "core/image_io.h"
#include "core/sha256.h"
#include "core/testing.h"
#include "metrics/psnr.h"

namespace wsnerf {
namespace {

Image Ramp(int64_t h, int64_t w, float offset) {
  Image image;
  image.data = (at::arange(h * w * 3, at::kFloat).reshape({h, w, 3}) / float(h * w * 3) * 0.8f +
                offset).contiguous();
  return image;
}

class EvaluateRendersTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::MakeTempDir("evaluate_renders"); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Write(const std::string& name, const Image& image) {
    const std::string path = dir_ + "/" + name;
    WriteImage(path, image);
    return path;
  }
  std::string dir_;
};

TEST_F(EvaluateRendersTest, ScoresTheSavedFilesAndHashesThem) {
  const std::string render = Write("render.png", Ramp(16, 20, 0.05f));
  const std::string gt = Write("gt.png", Ramp(16, 20, 0.0f));
  const MetricEvaluator evaluator("blurrf", MetricResources{});
  const RenderEvaluation out = EvaluateRenders(evaluator, {{"000", render, gt}});
  // The PSNR of the files as read back (8-bit PNGs), not of the float images written. The
  // protocol's own re-quantisation of the float32 pixels moves it
  // by 2.3e-6 dB (measured), hence 1e-4.
  const double expected = Psnr(ToSrgb(ReadImage(render)).data, ToSrgb(ReadImage(gt)).data);
  EXPECT_NEAR(out.summary.at("per_image").at("000").at("psnr").get<double>(), expected, 1e-4);
  EXPECT_GT(expected, 20.0);
  EXPECT_LT(expected, 40.0);
  EXPECT_EQ(out.render_sha256.at("000"), Sha256File(render));
  EXPECT_EQ(out.gt_sha256.at("000"), Sha256File(gt));
  EXPECT_GE(out.seconds, 0.0);
}

TEST_F(EvaluateRendersTest, NoReferenceProtocolNeverReadsTheGroundTruth) {
  const std::string render = Write("render.png", Ramp(192, 192, 0.05f));
  const MetricEvaluator evaluator("real", MetricResources{});
  const RenderEvaluation out = EvaluateRenders(evaluator, {{"000", render, dir_ + "/missing.png"}});
  EXPECT_TRUE(out.gt_sha256.empty());
  EXPECT_TRUE(out.summary.at("per_image").contains("000"));
}

TEST_F(EvaluateRendersTest, SizeMismatchNamesBothFiles) {
  const std::string render = Write("render.png", Ramp(16, 20, 0.05f));
  const std::string gt = Write("gt.png", Ramp(16, 24, 0.0f));
  const MetricEvaluator evaluator("blurrf", MetricResources{});
  try {
    EvaluateRenders(evaluator, {{"000", render, gt}});
    FAIL() << "expected a FileError";
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), render);
    EXPECT_NE(std::string(e.what()).find(gt), std::string::npos) << e.what();
  }
}

TEST_F(EvaluateRendersTest, MissingGroundTruthIsAFileError) {
  const std::string render = Write("render.png", Ramp(16, 20, 0.05f));
  const MetricEvaluator evaluator("blurrf", MetricResources{});
  EXPECT_THROW(EvaluateRenders(evaluator, {{"000", render, dir_ + "/missing.png"}}), FileError);
}

}  // namespace
}  // namespace wsnerf
