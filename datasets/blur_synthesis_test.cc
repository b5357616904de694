#include "datasets/blur_synthesis.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "datasets/procedural_scene.h"

namespace wsnerf {
namespace {

Camera TestCamera() {
  Camera c;
  c.width = 200;
  c.height = 100;
  c.fx = c.fy = 170;
  c.cx = 100;
  c.cy = 50;
  return c;
}

TEST(MotionBlur, CentralSubframeIsTheViewPose) {
  std::mt19937_64 rng(1);
  Camera cam = TestCamera();
  cam.world_from_camera.block<3, 1>(0, 3) = Eigen::Vector3d(0.1, -0.2, 0.3);
  MotionTrajectory tr = SampleMotionTrajectory(rng, cam, 3.0, -1, {});
  std::vector<Eigen::Matrix4d> poses = MotionSubframePoses(cam.world_from_camera, tr, 15);
  ASSERT_EQ(poses.size(), 15u);
  EXPECT_EQ(poses[7], cam.world_from_camera);
  EXPECT_GT((poses[0] - poses[14]).norm(), 1e-4);
  EXPECT_THROW(MotionSubframePoses(cam.world_from_camera, tr, 4), UserError);
}

TEST(MotionBlur, ImageSpaceExtentMatchesTheSampledBlur) {
  Camera cam = TestCamera();
  MotionSamplerOptions o;
  o.min_blur_fraction = o.max_blur_fraction = 0.05;  // 10 px
  o.max_curve = 0;
  for (uint64_t seed = 0; seed < 10; ++seed) {
    std::mt19937_64 rng(seed);
    MotionTrajectory tr = SampleMotionTrajectory(rng, cam, 3.0, -1, o);
    EXPECT_NEAR(tr.blur_pixels, 10.0, 1e-9);
    std::vector<Eigen::Matrix4d> poses = MotionSubframePoses(cam.world_from_camera, tr, 3);
    // A point at the typical depth on the optical axis: its image moves by ~ blur_pixels.
    Eigen::Vector4d p(0, 0, 3.0, 1);
    auto project = [&](const Eigen::Matrix4d& pose) {
      Eigen::Vector4d q = pose.inverse() * p;
      return Eigen::Vector2d(cam.fx * q.x() / q.z(), cam.fy * q.y() / q.z());
    };
    double moved = (project(poses[2]) - project(poses[0])).norm();
    EXPECT_GT(moved, 6.0);
    EXPECT_LT(moved, 14.0);
  }
}

TEST(MotionBlur, CorrelatedDirectionIsHonoured) {
  Camera cam = TestCamera();
  std::mt19937_64 rng(2);
  MotionTrajectory tr = SampleMotionTrajectory(rng, cam, 3.0, 1.0, {});
  EXPECT_DOUBLE_EQ(tr.direction_rad, 1.0);
}

TEST(Defocus, ApertureSamplesLieInTheDisc) {
  std::vector<Eigen::Vector2d> pts = ApertureSamples(32, 0.1);
  ASSERT_EQ(pts.size(), 32u);
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : pts) {
    EXPECT_LE(p.norm(), 0.1 + 1e-12);
    mean += p;
  }
  EXPECT_LT((mean / 32).norm(), 0.02);
  EXPECT_EQ(ApertureSamples(1, 0.1)[0], Eigen::Vector2d::Zero());
}

TEST(Defocus, CombinedSamplesPairTimesWithDistinctLensPoints) {
  MotionTrajectory tr;
  tr.translation = Eigen::Vector3d(0.01, 0, 0);
  DefocusParams df;
  df.focus_distance = 2;
  df.aperture_radius = 0.02;
  std::vector<ExposureSample> s = MotionDefocusSamples(Eigen::Matrix4d::Identity(), tr, df, 9);
  ASSERT_EQ(s.size(), 9u);
  for (size_t i = 0; i < s.size(); ++i) {
    for (size_t j = i + 1; j < s.size(); ++j) EXPECT_NE(s[i].lens, s[j].lens);
    EXPECT_EQ(s[i].focus_distance, 2);
  }
  EXPECT_EQ(s[4].world_from_camera, Eigen::Matrix4d::Identity());
}

}  // namespace
}  // namespace wsnerf
