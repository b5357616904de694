#include "core/camera.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace wsnerf {
namespace {

Camera TestCamera() {
  Camera c;
  c.fx = 100;
  c.fy = 110;
  c.cx = 32;
  c.cy = 24;
  c.width = 64;
  c.height = 48;
  Eigen::Matrix3d r = Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1, 0.1).normalized()).matrix();
  c.world_from_camera.block<3, 3>(0, 0) = r;
  c.world_from_camera.block<3, 1>(0, 3) = Eigen::Vector3d(1, -2, 0.5);
  return c;
}

TEST(CameraTest, CheckRejectsBadIntrinsicsAndPoses) {
  Camera c = TestCamera();
  EXPECT_NO_THROW(c.Check());
  Camera bad = c;
  bad.fx = -1;
  EXPECT_THROW(bad.Check(), UserError);
  bad = c;
  bad.cx = NAN;
  EXPECT_THROW(bad.Check(), UserError);
  bad = c;
  bad.world_from_camera(0, 0) = 2;
  EXPECT_THROW(bad.Check(), UserError);
}

TEST(CameraTest, RaysHitTheProjectedPoint) {
  Camera c = TestCamera();
  const Eigen::Vector3d point_camera(0.3, -0.2, 4.0);
  const Eigen::Vector2d pixel = c.Project(point_camera);
  Rays rays = GenerateRays(c, at::tensor({pixel.x(), pixel.y()}, at::kDouble).reshape({1, 2}));
  const Eigen::Vector3d world = c.Rotation() * point_camera + c.Center();
  Eigen::Vector3d o(rays.origins[0][0].item<float>(), rays.origins[0][1].item<float>(),
                    rays.origins[0][2].item<float>());
  Eigen::Vector3d d(rays.directions[0][0].item<float>(), rays.directions[0][1].item<float>(),
                    rays.directions[0][2].item<float>());
  EXPECT_NEAR(d.norm(), 1.0, 1e-6);
  EXPECT_NEAR(((world - o).normalized() - d).norm(), 0.0, 1e-6);
}

TEST(CameraTest, DistortionRoundTrips) {
  Camera c = TestCamera();
  c.distortion = {0.1, -0.05, 0.001, -0.002, 0.01};
  const Eigen::Vector3d p(0.4, 0.3, 1.0);
  const Eigen::Vector2d pixel = c.Project(p);
  const Eigen::Vector2d xy = c.PixelToNormalized(pixel);
  EXPECT_NEAR(xy.x(), 0.4, 1e-9);
  EXPECT_NEAR(xy.y(), 0.3, 1e-9);
}

TEST(CameraTest, ImageAndPatchRaysHaveExpectedCountsAndOrder) {
  Camera c = TestCamera();
  EXPECT_EQ(GenerateImageRays(c).Size(), 64 * 48);
  Rays patch = GeneratePatchRays(c, 10, 5, 4, 3);
  ASSERT_EQ(patch.Size(), 12);
  Rays first = GenerateRays(c, at::tensor({10.5, 5.5}, at::kDouble).reshape({1, 2}));
  Rays second_row = GenerateRays(c, at::tensor({10.5, 6.5}, at::kDouble).reshape({1, 2}));
  EXPECT_TRUE(at::allclose(patch.directions[0], first.directions[0]));
  EXPECT_TRUE(at::allclose(patch.directions[4], second_row.directions[0]));
}

TEST(CameraTest, PoseTensorRaysCarryGradients) {
  Camera c = TestCamera();
  at::Tensor pose = at::eye(4, at::kDouble).set_requires_grad(true);
  Rays rays = GenerateRaysWithPose(c, at::tensor({1.0, 2.0}, at::kDouble).reshape({1, 2}), pose);
  (rays.origins.sum() + rays.directions.sum()).backward();
  EXPECT_TRUE(pose.grad().defined());
  EXPECT_GT(pose.grad().abs().sum().item<double>(), 0);
}

TEST(CameraTest, AxisConventionsAreConsistent) {
  Camera c = TestCamera();
  const Eigen::Matrix4d cv = c.world_from_camera;
  const Eigen::Matrix4d gl = OpenGlFromOpenCv(cv);
  // OpenGL looks down -z: its -z axis is OpenCV's +z (forward).
  EXPECT_TRUE((-gl.block<3, 1>(0, 2)).isApprox(cv.block<3, 1>(0, 2)));
  EXPECT_TRUE(OpenCvFromOpenGl(gl).isApprox(cv));
  const Eigen::Matrix<double, 3, 4> llff = LlffFromOpenCv(cv);
  EXPECT_TRUE(llff.col(0).isApprox(cv.block<3, 1>(0, 1)));  // down
  EXPECT_TRUE(OpenCvFromLlff(llff).isApprox(cv));
  // COLMAP gives camera_from_world.
  const Eigen::Matrix3d r = cv.block<3, 3>(0, 0).transpose();
  const Eigen::Vector3d t = -r * cv.block<3, 1>(0, 3);
  EXPECT_TRUE(WorldFromCameraFromColmap(Eigen::Quaterniond(r), t).isApprox(cv, 1e-12));
}

TEST(CameraTest, ScaledHalvesIntrinsics) {
  Camera half = TestCamera().Scaled(0.5);
  EXPECT_DOUBLE_EQ(half.fx, 50);
  EXPECT_EQ(half.width, 32);
  EXPECT_EQ(half.height, 24);
}

}  // namespace
}  // namespace wsnerf
