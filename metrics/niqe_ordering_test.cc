#include "metrics/niqe_ordering.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/image.h"
#include "core/image_io.h"
#include "core/testing.h"

namespace wsnerf {
namespace {

// Smooth random texture: white noise low-passed at sigma 1 (natural-image-like local statistics).
at::Tensor Texture(uint64_t seed, int size) {
  at::manual_seed(seed);
  at::Tensor noise = at::rand({size, size, 3}, at::kFloat).contiguous();
  cv::Mat m(size, size, CV_32FC3, noise.data_ptr<float>());
  cv::Mat smooth;
  cv::GaussianBlur(m, smooth, cv::Size(0, 0), 1.0);
  return at::from_blob(smooth.data, {size, size, 3}, at::kFloat).clone().clamp(0, 1);
}

at::Tensor Blur(const at::Tensor& hwc, double sigma) {
  at::Tensor c = hwc.contiguous();
  cv::Mat m(c.size(0), c.size(1), CV_32FC3, c.data_ptr<float>());
  cv::Mat out;
  cv::GaussianBlur(m, out, cv::Size(0, 0), sigma);
  return at::from_blob(out.data, c.sizes(), at::kFloat).clone();
}

void Save(const std::string& path, const at::Tensor& hwc) {
  Image image;
  image.data = hwc;
  WriteImage(path, image);
}

class NiqeOrderingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::MakeTempDir("niqe_ordering");
    std::filesystem::create_directories(dir_ + "/sharp");
    std::filesystem::create_directories(dir_ + "/blurry");
    std::vector<std::string> sharp_paths;
    for (int i = 0; i < 3; ++i) {
      const at::Tensor sharp = Texture(10 + i, 128);
      const std::string stem = "00" + std::to_string(i) + ".png";
      Save(dir_ + "/sharp/" + stem, sharp);
      Save(dir_ + "/blurry/" + stem, Blur(sharp, 2.5));
      sharp_paths.push_back(dir_ + "/sharp/" + stem);
    }
    // A pristine model fitted on the sharp views themselves: they must come out more natural.
    NiqeFitOptions fit;
    fit.block_size = 32;
    fit.sharpness_threshold = 0;
    model_ = FitNiqeModel(sharp_paths, fit).model;
    options_.block_size = 32;
  }
  std::string dir_;
  NiqeModel model_;
  NiqeOptions options_;
};

TEST_F(NiqeOrderingTest, SharpBelowBlurryOnEveryView) {
  const NiqeOrdering o =
      CheckNiqeOrdering(dir_ + "/sharp", dir_ + "/blurry", model_, options_);
  ASSERT_EQ(o.views.size(), 3u);
  EXPECT_EQ(o.Ordered(), 3);
  EXPECT_TRUE(o.AllOrdered());
  EXPECT_GT(o.MinMargin(), 0.0);
  const Json j = o.ToJson();
  EXPECT_EQ(j.at("sharp_below_blurry").get<int>(), 3);
  EXPECT_TRUE(j.at("all_ordered").get<bool>());
  EXPECT_LT(j.at("per_view").at("000").at("sharp").get<double>(),
            j.at("per_view").at("000").at("blurry").get<double>());
}

TEST_F(NiqeOrderingTest, SwappedFoldersAreInvertedOnEveryView) {
  const NiqeOrdering o =
      CheckNiqeOrdering(dir_ + "/blurry", dir_ + "/sharp", model_, options_);
  EXPECT_EQ(o.Ordered(), 0);
  EXPECT_FALSE(o.AllOrdered());
  EXPECT_LT(o.MinMargin(), 0.0);
}

TEST_F(NiqeOrderingTest, AStemOnOneSideOnlyIsAUserError) {
  std::filesystem::remove(dir_ + "/blurry/001.png");
  EXPECT_THROW(CheckNiqeOrdering(dir_ + "/sharp", dir_ + "/blurry", model_, options_), UserError);
}

}  // namespace
}  // namespace wsnerf
