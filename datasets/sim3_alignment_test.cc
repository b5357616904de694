#include "datasets/sim3_alignment.h"

#include <gtest/gtest.h>

#include <random>

#include "core/error.h"

namespace wsnerf {
namespace {

std::vector<Camera> RandomCameras(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Camera> cams;
  for (int i = 0; i < n; ++i) {
    Camera c;
    c.width = 10; c.height = 10; c.fx = c.fy = 10; c.cx = c.cy = 5;
    Eigen::Vector3d w(u(rng), u(rng), u(rng));
    c.world_from_camera.block<3, 3>(0, 0) = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    c.world_from_camera.block<3, 1>(0, 3) = Eigen::Vector3d(u(rng), u(rng), u(rng));
    cams.push_back(c);
  }
  return cams;
}

Sim3 KnownSim3() {
  Sim3 s;
  s.scale = 2.5;
  s.rotation = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  s.translation = Eigen::Vector3d(0.3, -1.2, 4.0);
  return s;
}

TEST(Sim3Alignment, RecoversAKnownSimilarityExactly) {
  std::vector<Camera> src = RandomCameras(12, 1);
  Sim3 truth = KnownSim3();
  std::vector<Camera> tgt = src;
  for (Camera& c : tgt) c.world_from_camera = truth.ApplyToPose(c.world_from_camera);
  Sim3 fit = AlignCameras(src, tgt);
  EXPECT_NEAR(fit.scale, truth.scale, 1e-9);
  EXPECT_LT((fit.rotation - truth.rotation).norm(), 1e-9);
  EXPECT_LT((fit.translation - truth.translation).norm(), 1e-9);
  PoseErrors e = ComputePoseErrors(src, tgt, fit);
  EXPECT_LT(e.ate_rmse, 1e-9);
  EXPECT_LT(e.rotation_mean_deg, 1e-6);
  EXPECT_EQ(e.count, 12);
  // The Umeyama start alone is exact too on noise-free data.
  std::vector<Eigen::Vector3d> a, b;
  for (size_t i = 0; i < src.size(); ++i) a.push_back(src[i].Center()), b.push_back(tgt[i].Center());
  Sim3 u = UmeyamaSim3(a, b);
  EXPECT_NEAR(u.scale, truth.scale, 1e-9);
}

TEST(Sim3Alignment, HuberFitResistsAnOutlier) {
  std::vector<Camera> src = RandomCameras(20, 2);
  Sim3 truth = KnownSim3();
  std::vector<Camera> tgt = src;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0, 1e-3);
  for (Camera& c : tgt) {
    c.world_from_camera = truth.ApplyToPose(c.world_from_camera);
    c.world_from_camera.block<3, 1>(0, 3) += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  }
  tgt[5].world_from_camera.block<3, 1>(0, 3) += Eigen::Vector3d(3, -2, 5);  // a wrongly registered view
  Sim3 robust = AlignCameras(src, tgt);
  std::vector<Eigen::Vector3d> a, b;
  for (size_t i = 0; i < src.size(); ++i) a.push_back(src[i].Center()), b.push_back(tgt[i].Center());
  Sim3 ls = UmeyamaSim3(a, b);
  EXPECT_LT(std::abs(robust.scale - truth.scale), 0.01);
  EXPECT_LT(std::abs(robust.scale - truth.scale), std::abs(ls.scale - truth.scale));
  EXPECT_LT((robust.translation - truth.translation).norm(), 0.02);
  // ATE on the inliers is at the noise level.
  std::vector<Camera> s_in, t_in;
  for (size_t i = 0; i < src.size(); ++i) {
    if (i == 5) continue;
    s_in.push_back(src[i]);
    t_in.push_back(tgt[i]);
  }
  EXPECT_LT(ComputePoseErrors(s_in, t_in, robust).ate_rmse, 5e-3);
}

TEST(Sim3Alignment, UmeyamaNeverReturnsAReflection) {
  // Mirrored targets: the best proper rotation, det +1, and a positive scale.
  std::vector<Camera> src = RandomCameras(10, 4);
  std::vector<Eigen::Vector3d> a, b;
  for (const Camera& c : src) {
    a.push_back(c.Center());
    b.push_back(Eigen::Vector3d(-c.Center().x(), c.Center().y(), c.Center().z()));
  }
  Sim3 u = UmeyamaSim3(a, b);
  EXPECT_NEAR(u.rotation.determinant(), 1.0, 1e-12);
  EXPECT_LT((u.rotation.transpose() * u.rotation - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_GT(u.scale, 0.0);
}

TEST(Sim3Alignment, UmeyamaRejectsDegeneratePoints) {
  const std::vector<Eigen::Vector3d> same(4, Eigen::Vector3d(1, 2, 3));
  const std::vector<Eigen::Vector3d> spread = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  EXPECT_THROW(UmeyamaSim3(same, spread), UserError);
  EXPECT_THROW(UmeyamaSim3(spread, same), UserError);
  EXPECT_THROW(UmeyamaSim3({spread[0], spread[1]}, {spread[0], spread[1]}), UserError);
  EXPECT_THROW(UmeyamaSim3(spread, {spread[0], spread[1], spread[2]}), UserError);
}

TEST(Sim3Alignment, InverseAndErrors) {
  Sim3 s = KnownSim3();
  Eigen::Vector3d x(1, 2, 3);
  EXPECT_LT((s.Inverse().Apply(s.Apply(x)) - x).norm(), 1e-12);
  EXPECT_THROW(AlignCameras(RandomCameras(2, 1), RandomCameras(2, 2)), UserError);
  EXPECT_THROW(AlignCameras(RandomCameras(3, 1), RandomCameras(4, 2)), UserError);
}

}  // namespace
}  // namespace wsnerf
