// `wsnerf eval` and `wsnerf niqe-fit` end to end on the calibration images.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "core/json_config.h"
#include "core/testing.h"

namespace wsnerf {
namespace {

using Result = testing::CommandResult;

Result RunWsnerf(const std::string& args) {
  return testing::RunCommand(std::string(WSNERF_EXE) + " " + args);
}

std::string Calib(const std::string& sub) { return testing::SharedData("iqa_calibration/" + sub); }

TEST(EvalCommand, BlurrfOnCalibrationPairsWritesResults) {
  const std::string dir = testing::MakeTempDir("eval_blurrf");
  const Result r = RunWsnerf("eval --pred " + Calib("dist") + " --gt " + Calib("ref") +
                             " --out " + dir + "/results.json --models " + dir);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("ssim_deblurnerf"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("lpips_alex: absent"), std::string::npos) << r.output;
  const Json j = ReadJsonFile(dir + "/results.json");
  EXPECT_EQ(j["protocol"], "blurrf");
  EXPECT_EQ(j["count"], 5);
  // BMPs are 8-bit already, so the blurrf quantisation changes nothing: the CSV's value.
  EXPECT_NEAR(j["per_image"]["I04"]["psnr"].get<double>(), 20.987196, 1e-4);
  EXPECT_NEAR(j["per_image"]["I04"]["ssim_deblurnerf"].get<double>(), 0.691814, 1e-5);
  EXPECT_EQ(j["per_image"]["I04"]["lpips_alex"], "absent");
  EXPECT_EQ(j["weights"]["lpips_alex"], "absent");
  EXPECT_EQ(j["pred"]["files"].size(), 5u);
  EXPECT_EQ(j["gt"]["sha256"].get<std::string>().size(), 64u);
  const double mean_psnr = j["mean"]["psnr"].get<double>();
  EXPECT_NEAR(mean_psnr, (21.113634 + 20.987196 + 27.013871 + 23.300255 + 21.618650) / 5, 1e-4);
}

TEST(EvalCommand, NerfbaselinesWithNiqeModelAndRealWithPredOnly) {
  const std::string dir = testing::MakeTempDir("eval_real");
  const std::string niqe = testing::SharedData("niqe/modelparameters.mat");
  Result r = RunWsnerf("eval --protocol nerfbaselines --pred " + Calib("dist") + " --gt " +
                       Calib("ref") + " --models " + dir);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("ssim_gauss"), std::string::npos);
  r = RunWsnerf("eval --protocol real --pred " + Calib("dist") + " --niqe-model " + niqe +
                " --models " + dir + " --out " + dir + "/real.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Json j = ReadJsonFile(dir + "/real.json");
  EXPECT_NEAR(j["per_image"]["I04"]["niqe"].get<double>(), 3.65492152353770, 4e-4);
  EXPECT_EQ(j["per_image"]["I04"]["arniqa"], "absent");
  EXPECT_TRUE(j["weights"]["niqe"].contains("sha256"));
  EXPECT_FALSE(j.contains("gt"));
}

TEST(EvalCommand, RefusesMissingPartnersAndSizeMismatch) {
  namespace fs = std::filesystem;
  const std::string dir = testing::MakeTempDir("eval_bad");
  fs::create_directories(dir + "/pred");
  fs::create_directories(dir + "/gt");
  fs::copy_file(Calib("dist/I03.bmp"), dir + "/pred/I03.bmp");
  fs::copy_file(Calib("dist/I04.bmp"), dir + "/pred/I04.bmp");
  fs::copy_file(Calib("ref/I03.bmp"), dir + "/gt/I03.bmp");
  Result r = RunWsnerf("eval --pred " + dir + "/pred --gt " + dir + "/gt");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("I04"), std::string::npos) << r.output;
  fs::copy_file(Calib("baboon.png"), dir + "/gt/I04.png");
  r = RunWsnerf("eval --pred " + dir + "/pred --gt " + dir + "/gt");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("sizes differ"), std::string::npos) << r.output;
  r = RunWsnerf("eval --pred " + dir + "/pred");  // blurrf needs --gt
  EXPECT_EQ(r.exit_code, 2) << r.output;
  r = RunWsnerf("eval --pred " + dir + "/pred --gt " + dir + "/gt --protocol bogus");
  EXPECT_EQ(r.exit_code, 2) << r.output;
}

TEST(NiqeFitCommand, FitsAModelThatEvalCanUse) {
  const std::string dir = testing::MakeTempDir("niqe_fit_cmd");
  Result r = RunWsnerf("niqe-fit " + Calib("ref") + " --out " + dir + "/model.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Json model = ReadJsonFile(dir + "/model.json");
  EXPECT_EQ(model["mu"].size(), 36u);
  EXPECT_EQ(model["info"]["images"], 5);
  r = RunWsnerf("eval --protocol real --pred " + Calib("ref") + " --niqe-model " + dir +
                "/model.json --models " + dir);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  r = RunWsnerf("niqe-fit " + dir + "/nothing_here --out " + dir + "/m2.json");
  EXPECT_EQ(r.exit_code, 2) << r.output;
}

}  // namespace
}  // namespace wsnerf

namespace wsnerf {
namespace {

TEST(EvalCommand, AllProtocolShowsEveryConventionAndMarksMissingWeightsAbsent) {
  const testing::CommandResult r = testing::RunCommand(
      std::string(WSNERF_EXE) + " eval --protocol all --pred " +
      testing::SharedData("iqa_calibration/dist") + " --gt " +
      testing::SharedData("iqa_calibration/ref") + " --niqe-model " +
      testing::SharedData("niqe/modelparameters.mat"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* column : {"psnr_chmean", "ssim_deblurnerf", "ssim_gauss", "ssim_matlab", "niqe"})
    EXPECT_NE(r.output.find(column), std::string::npos) << column;
  EXPECT_NE(r.output.find("3.65492"), std::string::npos) << r.output;  // NIQE of I04
  EXPECT_NE(r.output.find("0.932519"), std::string::npos) << r.output;  // Gaussian SSIM of I04
  EXPECT_NE(r.output.find("lpips_alex: absent"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("arniqa: absent"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace wsnerf
