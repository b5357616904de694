#pragma once
// Our multithreaded CPU ray tracer over the analytic primitives of a ProceduralScene (a bounding
// sphere test per primitive; scenes have at most ~30 primitives, so no BVH is needed). Direct
// lighting from spherical area lights with stratified shadow rays (soft shadows), Lambertian +
// Blinn-Phong, constant ambient. Returns linear radiance (scaled by scene.exposure) and z-depth.
//
// Determinism: every pixel draws its random numbers from a hash of (seed, pixel index) and the
// same stream is restarted for every sub-sample, so the output does not depend on the thread
// count, and a set of identical sub-samples averages exactly to the single-sample render (the
// "zero motion / zero aperture gives blur == sharp" property).

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <vector>

#include "core/camera.h"
#include "datasets/procedural_scene.h"

namespace wsnerf {

// One sub-sample of an exposure: a pose (motion blur) and a thin-lens offset (defocus).
struct ExposureSample {
  Eigen::Matrix4d world_from_camera = Eigen::Matrix4d::Identity();
  Eigen::Vector2d lens = Eigen::Vector2d::Zero();  // point on the aperture, camera x/y, world units
  double focus_distance = 1.0;                     // z-distance of the plane in focus
};

struct RayTracerOptions {
  int pixel_samples = 1;   // stratified primary samples per pixel and sub-sample (1 = centre)
  int shadow_samples = 2;  // shadow rays per light per shading point
  int threads = 0;         // 0 = std::thread::hardware_concurrency()
  uint64_t seed = 0;       // pixel random streams
  // Index of the sub-sample whose pixel-centre ray gives the depth map (-1: no depth).
  int depth_sample = 0;
  // Rotate the lens sample pattern per pixel (hides the structure of few aperture samples).
  bool rotate_lens_per_pixel = true;
  void Check() const;
};

struct RayTracerOutput {
  int width = 0, height = 0;
  std::vector<float> radiance;  // H*W*3 row-major linear RGB (mean over sub-samples)
  std::vector<float> depth;     // H*W camera z-depth, empty when depth_sample < 0
};

// Renders the mean over `samples` with the intrinsics of `camera` (its pose is not used).
RayTracerOutput RenderAverage(const ProceduralScene& scene, const Camera& camera,
                           const std::vector<ExposureSample>& samples, const RayTracerOptions& options);

// Convenience: one pinhole sample at the camera's pose.
RayTracerOutput RenderPinhole(const ProceduralScene& scene, const Camera& camera,
                           const RayTracerOptions& options);

// First hit distance along a world ray (internal, exposed for tests); returns false on a miss.
bool TraceDistance(const ProceduralScene& scene, const Eigen::Vector3d& origin,
                   const Eigen::Vector3d& direction, double* t);

// Shared thread pool helper: calls fn(row) for rows 0..count-1 over `threads` threads.
void ParallelForRows(int count, int threads, const std::function<void(int)>& fn);

}  // namespace wsnerf
