// Runs the real colmap program on generated scenes and checks the pose accuracy against the
// generator's exact poses.
//
// Bound (sharp views): the rig spans ~0.7 x 0.4 scene units at ~3.5 units from the target, so
// the RMS spread of the camera centres is ~0.27. On 128x96 renders SIFT keypoints are good to
// ~0.3 px of a 111 px focal length (~0.15 deg); with a baseline/distance ratio of ~1/5 a camera
// centre is then determined to ~ distance * angle * 5 ~ 0.02-0.05 units, i.e. ~10% of the
// spread. We require ATE < 12% of the spread (measured: ~7%) and a mean rotation error below
// 1 degree (measured: ~0.3); a broken convention (axes, quaternion order, LLFF columns, hold
// order) gives errors of the order of the spread itself and tens of degrees.
// COLMAP's threaded mapper is not deterministic: once in CI it registered 3 of 34 sharp views;
// RunColmap reruns it with the next seed while views are missing (mapper_attempts, printed).
// Blurry views (RSBlur noise + motion blur, mode blurry): every view must register, the ATE must
// stay below 30% of the spread and the mean rotation error below 2 degrees (measured in two runs:
// all 34 registered in one mapper run, ATE 15% and 17% of the spread (~14% earlier), 0.51 and
// 0.72 deg). A colmap error or a view left unregistered after the mapper reruns fails the test.

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "core/testing.h"
#include "datasets/colmap_runner.h"
#include "datasets/generator.h"
#include "datasets/scene_io.h"

namespace wsnerf {
namespace {

namespace fs = std::filesystem;

double RmsSpread(const Scene& s) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const View& v : s.views) mean += v.camera.Center();
  mean /= s.views.size();
  double sum = 0;
  for (const View& v : s.views) sum += (v.camera.Center() - mean).squaredNorm();
  return std::sqrt(sum / s.views.size());
}

TEST(ColmapE2e, SharpAndBlurryViewsRegisterAccurately) {
  try {
    DetectColmapVersion("colmap");
  } catch (const std::exception& e) {
    GTEST_SKIP() << "colmap not available: " << e.what();
  }
  const std::string out = testing::MakeTempDir("colmap_e2e");
  const std::string dir = out + "/scene";
  GenerateOneScene(dir, BlurSplit::kMotion, false, 2024, GetGeneratorPreset("tiny"), 34, 2, false);
  Scene gt = ReadScene(dir);
  const double spread = RmsSpread(gt);

  // 1. Sharp renders: the training views' GT (images_test/) + nv/, through mode deblurred+nv.
  ColmapRunOptions sharp;
  sharp.mode = ColmapPoseMode::kDeblurredPlusNv;
  sharp.deblurred_dir = dir + "/images_test";
  sharp.workspace = out + "/work_sharp";
  sharp.output_dir = out + "/est_sharp";
  ColmapRunResult rs = RunColmap(dir, sharp);
  EXPECT_TRUE(rs.failed.empty()) << rs.failed.size() << " sharp views did not register";
  GtComparison cs = CompareToGroundTruth(rs.scene, gt);
  std::printf("{\"colmap_e2e\":\"sharp\",\"registered\":%zu,\"of\":%zu,\"mapper_attempts\":%d,"
              "\"ate\":%.6g,\"ate_rel\":%.4g,\"rot_deg\":%.4g,\"spread\":%.4g}\n",
              rs.registered.size(), rs.image_names.size(), rs.mapper_attempts, cs.all.ate_rmse,
              cs.all.ate_rmse / spread, cs.all.rotation_mean_deg, spread);
  EXPECT_LT(cs.all.ate_rmse, 0.12 * spread);
  EXPECT_LT(cs.all.rotation_mean_deg, 1.0);
  EXPECT_TRUE(rs.wrote_pose_files);
  EXPECT_TRUE(fs::exists(out + "/est_sharp/poses_bounds.npy"));
  EXPECT_TRUE(fs::exists(out + "/est_sharp/sparse/0/images.bin"));

  // 2. Blurry training views + sharp nv/ (mode blurry): every view must register (RunColmap
  // reruns the mapper while some are missing) and the model must be close to the truth.
  ColmapRunOptions blurry;
  blurry.workspace = out + "/work_blurry";
  blurry.output_dir = out + "/est_blurry";
  ColmapRunResult rb;
  try {
    rb = RunColmap(dir, blurry);
  } catch (const std::exception& e) {
    FAIL() << "colmap failed on the blurry views: " << e.what();
  }
  std::printf("{\"colmap_e2e\":\"blurry\",\"registered\":%zu,\"of\":%zu,\"mapper_attempts\":%d}\n",
              rb.registered.size(), rb.image_names.size(), rb.mapper_attempts);
  EXPECT_TRUE(rb.failed.empty()) << rb.failed.size() << " of " << rb.image_names.size()
                                 << " blurry views did not register";
  ASSERT_GE(rb.registered.size(), 3u) << "too few blurry views registered to compare poses";
  GtComparison cb = CompareToGroundTruth(rb.scene, gt);
  std::printf("{\"colmap_e2e\":\"blurry\",\"ate\":%.6g,\"ate_rel\":%.4g,\"rot_deg\":%.4g,"
              "\"train_ate\":%.6g,\"test_ate\":%.6g}\n",
              cb.all.ate_rmse, cb.all.ate_rmse / spread, cb.all.rotation_mean_deg,
              cb.train.ate_rmse, cb.test.ate_rmse);
  // Blurry views are allowed to be worse than sharp ones, but not garbage (see the header).
  EXPECT_LT(cb.all.ate_rmse, 0.3 * spread);
  EXPECT_LT(cb.all.rotation_mean_deg, 2.0);
  EXPECT_TRUE(rb.wrote_pose_files);
}

TEST(ColmapE2e, MissingProgramIsAClearUserError) {
  try {
    DetectColmapVersion("/nonexistent/colmap");
    FAIL();
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("could not be run"), std::string::npos);
  }
  ColmapVersion v;
  v.major = 3; v.minor = 13;
  EXPECT_EQ(ColmapOptionNamesFor(v).extraction_use_gpu, "FeatureExtraction.use_gpu");
  v.minor = 8;
  EXPECT_EQ(ColmapOptionNamesFor(v).extraction_use_gpu, "SiftExtraction.use_gpu");
  EXPECT_EQ(ColmapOptionNamesFor(v).guided_matching, "SiftMatching.guided_matching");
}

}  // namespace
}  // namespace wsnerf
