#include "datasets/ray_tracer.h"

#include <gtest/gtest.h>

#include <cmath>

#include "datasets/blur_synthesis.h"
#include "datasets/procedural_scene.h"

namespace wsnerf {
namespace {

struct Fixture {
  ProceduralScene scene = MakeProceduralScene(7);
  Camera camera = MakeForwardFacingRig(scene, 7, 40, 30, 9)[3];
  RayTracerOptions options;
  Fixture() {
    options.threads = 2;
    options.seed = 11;
    options.pixel_samples = 2;
  }
};

double GradientEnergy(const RayTracerOutput& r) {
  double e = 0;
  for (int y = 0; y + 1 < r.height; ++y) {
    for (int x = 0; x + 1 < r.width; ++x) {
      for (int c = 0; c < 3; ++c) {
        size_t i = (static_cast<size_t>(y) * r.width + x) * 3 + c;
        double dx = r.radiance[i + 3] - r.radiance[i];
        double dy = r.radiance[i + static_cast<size_t>(r.width) * 3] - r.radiance[i];
        e += dx * dx + dy * dy;
      }
    }
  }
  return e;
}

double MaxAbsDiff(const std::vector<float>& a, const std::vector<float>& b) {
  EXPECT_EQ(a.size(), b.size());
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, static_cast<double>(std::abs(a[i] - b[i])));
  return m;
}

TEST(RayTracer, RendersFiniteRadianceAndPositiveDepth) {
  Fixture f;
  RayTracerOutput r = RenderPinhole(f.scene, f.camera, f.options);
  ASSERT_EQ(r.radiance.size(), 40u * 30u * 3u);
  ASSERT_EQ(r.depth.size(), 40u * 30u);
  double sum = 0;
  for (float v : r.radiance) {
    ASSERT_TRUE(std::isfinite(v));
    ASSERT_GE(v, 0.0f);
    sum += v;
  }
  EXPECT_GT(sum, 0.0);
  for (float d : r.depth) {
    ASSERT_TRUE(std::isfinite(d));
    ASSERT_GT(d, 0.0f);
    ASSERT_LT(d, 20.0f);  // inside the room
  }
}

TEST(RayTracer, ZeroMotionGivesTheSharpImage) {
  Fixture f;
  MotionTrajectory none;
  RayTracerOutput blur = RenderAverage(f.scene, f.camera, MotionSamples(f.camera.world_from_camera, none, 7), f.options);
  RayTracerOutput sharp = RenderPinhole(f.scene, f.camera, f.options);
  EXPECT_LE(MaxAbsDiff(blur.radiance, sharp.radiance), 1e-6);
  EXPECT_LE(MaxAbsDiff(blur.depth, sharp.depth), 1e-6);
}

TEST(RayTracer, ZeroApertureGivesThePinholeImage) {
  Fixture f;
  DefocusParams df;
  df.focus_distance = 3.0;
  df.aperture_radius = 0.0;
  RayTracerOutput blur = RenderAverage(f.scene, f.camera, DefocusSamples(f.camera.world_from_camera, df, 9), f.options);
  RayTracerOutput sharp = RenderPinhole(f.scene, f.camera, f.options);
  EXPECT_LE(MaxAbsDiff(blur.radiance, sharp.radiance), 1e-6);
}

TEST(RayTracer, MotionBlurAndDefocusLowerGradientEnergy) {
  Fixture f;
  RayTracerOutput sharp = RenderPinhole(f.scene, f.camera, f.options);
  std::mt19937_64 rng(3);
  MotionSamplerOptions mo;
  mo.min_blur_fraction = mo.max_blur_fraction = 0.06;
  MotionTrajectory tr = SampleMotionTrajectory(rng, f.camera, 3.5, -1, mo);
  RayTracerOutput motion = RenderAverage(f.scene, f.camera, MotionSamples(f.camera.world_from_camera, tr, 9), f.options);
  DefocusParams df;
  df.focus_distance = 1.0;  // near focus: the room far behind is out of focus
  df.aperture_radius = 0.05;
  RayTracerOutput defocus = RenderAverage(f.scene, f.camera, DefocusSamples(f.camera.world_from_camera, df, 12), f.options);
  const double e_sharp = GradientEnergy(sharp);
  EXPECT_LT(GradientEnergy(motion), 0.9 * e_sharp);
  EXPECT_LT(GradientEnergy(defocus), 0.9 * e_sharp);
}

TEST(RayTracer, OutputDoesNotDependOnThreadCount) {
  Fixture f;
  std::mt19937_64 rng(5);
  MotionTrajectory tr = SampleMotionTrajectory(rng, f.camera, 3.5, -1, {});
  std::vector<ExposureSample> samples = MotionSamples(f.camera.world_from_camera, tr, 5);
  f.options.threads = 1;
  RayTracerOutput a = RenderAverage(f.scene, f.camera, samples, f.options);
  f.options.threads = 3;
  RayTracerOutput b = RenderAverage(f.scene, f.camera, samples, f.options);
  EXPECT_EQ(a.radiance, b.radiance);
  EXPECT_EQ(a.depth, b.depth);
}

TEST(RayTracer, TraceDistanceHitsTheBackWall) {
  ProceduralScene scene = MakeProceduralScene(1);
  scene.shapes.clear();
  double t = 0;
  ASSERT_TRUE(TraceDistance(scene, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), &t));
  EXPECT_NEAR(t, scene.back_z, 1e-9);
}

TEST(ProceduralScene, SeededAndWithinTheSpecifiedCounts) {
  for (uint64_t seed = 0; seed < 20; ++seed) {
    ProceduralScene s = MakeProceduralScene(seed);
    EXPECT_GE(s.shapes.size(), 6u);
    EXPECT_LE(s.shapes.size(), 20u);
    EXPECT_GE(s.lights.size(), 1u);
    EXPECT_LE(s.lights.size(), 2u);
  }
  EXPECT_EQ(ProceduralSceneJson(MakeProceduralScene(4)).dump(), ProceduralSceneJson(MakeProceduralScene(4)).dump());
  EXPECT_NE(ProceduralSceneJson(MakeProceduralScene(4)).dump(), ProceduralSceneJson(MakeProceduralScene(5)).dump());
}

TEST(ProceduralScene, RigHas34ForwardFacingPosesLookingAtTheTarget) {
  ProceduralScene s = MakeProceduralScene(2);
  std::vector<Camera> rig = MakeForwardFacingRig(s, 2, 128, 96, 34);
  ASSERT_EQ(rig.size(), 34u);
  for (const Camera& c : rig) {
    EXPECT_NO_THROW(c.Check());
    Eigen::Vector3d to_target = (s.look_at - c.Center()).normalized();
    EXPECT_GT(c.Rotation().col(2).dot(to_target), 0.999);  // z forward towards the target
    EXPECT_GT(c.Rotation().col(1).y(), 0.9);               // y down
  }
}

}  // namespace
}  // namespace wsnerf
