#include "core/image_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/testing.h"

namespace wsnerf {
namespace {

class ImageIoTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::MakeTempDir("image_io"); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Path(const std::string& name) const { return dir_ + "/" + name; }
  static Image Gradient() {
    at::Tensor data = at::empty({6, 7, 3});
    for (int y = 0; y < 6; ++y)
      for (int x = 0; x < 7; ++x)
        for (int c = 0; c < 3; ++c) data[y][x][c] = ((y * 7 + x) * 3 + c) / 125.0f;
    return {data, ColorSpace::kSrgb};
  }
  std::string dir_;
};

TEST_F(ImageIoTest, Png8RoundTripIsExactOn8BitGrid) {
  Image image = Gradient();
  image.data = QuantizeTo8Bit(image.data);
  WriteImage(Path("a.png"), image);
  Image back = ReadImage(Path("a.png"));
  EXPECT_EQ(back.color_space, ColorSpace::kSrgb);
  EXPECT_TRUE(at::allclose(back.data, image.data, 0, 1e-7));
}

TEST_F(ImageIoTest, Png16AndTiffKeepMorePrecision) {
  Image image = Gradient();
  for (const char* name : {"b.png", "b.tif"}) {
    ImageWriteOptions options;
    options.bits = 16;
    WriteImage(Path(name), image, options);
    Image back = ReadImage(Path(name));
    EXPECT_LT((back.data - image.data).abs().max().item<float>(), 1.0f / 65535) << name;
  }
}

TEST_F(ImageIoTest, ExrStoresLinearAndBmpJpegRead) {
  Image image = Gradient();
  WriteImage(Path("c.exr"), image);
  Image exr = ReadImage(Path("c.exr"));
  EXPECT_EQ(exr.color_space, ColorSpace::kLinear);
  EXPECT_LT((exr.data - SrgbToLinear(image.data)).abs().max().item<float>(), 1e-6);
  WriteImage(Path("d.bmp"), image);
  EXPECT_LT((ReadImage(Path("d.bmp")).data - image.data).abs().max().item<float>(), 0.5 / 255 + 1e-6);
  WriteImage(Path("e.jpg"), image);
  EXPECT_EQ(ReadImage(Path("e.jpg")).data.sizes(), image.data.sizes());
}

TEST_F(ImageIoTest, AlphaIsDroppedOrComposited) {
  Image rgba{at::full({2, 2, 4}, 0.5f), ColorSpace::kSrgb};
  rgba.data.select(2, 3).fill_(0.0f);
  WriteImage(Path("f.png"), rgba);
  Image dropped = ReadImage(Path("f.png"));
  EXPECT_EQ(dropped.Channels(), 3);
  ImageReadOptions composite;
  composite.drop_alpha = false;
  EXPECT_FLOAT_EQ(ReadImage(Path("f.png"), composite).data.max().item<float>(), 0.0f);
}

TEST_F(ImageIoTest, MissingEmptyCorruptTruncatedAndUnsupportedFilesNameThePath) {
  auto expect_file_error = [](const std::string& path) {
    try {
      ReadImage(path);
      ADD_FAILURE() << "no error for " << path;
    } catch (const FileError& e) {
      EXPECT_EQ(e.path(), path);
    }
  };
  expect_file_error(Path("missing.png"));
  WriteFileAtomic(Path("empty.png"), "");
  expect_file_error(Path("empty.png"));
  WriteFileAtomic(Path("junk.png"), std::string(200, 'x'));
  expect_file_error(Path("junk.png"));
  WriteFileAtomic(Path("notes.xyz"), "hello");
  expect_file_error(Path("notes.xyz"));
  Image image = Gradient();
  WriteImage(Path("full.png"), image);
  const std::string bytes = ReadFileToString(Path("full.png"));
  WriteFileAtomic(Path("cut.png"), bytes.substr(0, bytes.size() / 2));
  expect_file_error(Path("cut.png"));
  EXPECT_THROW(WriteImage(Path("bad.unknownext"), image), FileError);
  Image nan_image{at::full({2, 2, 3}, NAN), ColorSpace::kSrgb};
  EXPECT_THROW(WriteImage(Path("nan.png"), nan_image), UserError);
}

TEST_F(ImageIoTest, ReadsTheCalibrationBmp) {
  const std::string path = testing::SharedData("iqa_calibration/ref/I04.bmp");
  ASSERT_TRUE(std::filesystem::exists(path)) << "shared data not found: " << path;
  Image image = ReadImage(path);
  EXPECT_EQ(image.Width(), 512);
  EXPECT_EQ(image.Height(), 384);
  EXPECT_EQ(image.Channels(), 3);
}

// A header may claim a huge image; the reader refuses it before allocating (a PFM of
// 60000 x 60000 declared in 20 bytes).
TEST(ImageIoLimits, ImplausiblyLargeDeclaredSizesAreRefusedBeforeDecoding) {
  const std::string dir = testing::MakeTempDir("image_huge");
  const std::string path = dir + "/huge.pfm";
  WriteFileAtomic(path, "PF\n60000 60000\n-1.0\n" + std::string(12, '\0'));
  try {
    (void)ReadImage(path);
    FAIL() << "accepted";
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), path);
    EXPECT_NE(std::string(e.what()).find("exceeds the limit"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace wsnerf
