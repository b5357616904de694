#pragma once
// Render a batch of rays through a RadianceField: march (empty-space skipping with the
// occupancy grid), query the field on the packed samples (positions = o + t d built with autograd,
// so gradients reach the ray origins and directions and through them the camera poses), and
// composite. Differentiable w.r.t. field parameters, origins and directions. Batch all virtual
// cameras of a step into one call (tens of thousands of rays).

#include "core/camera.h"
#include "engine/field/field.h"
#include "engine/field/occupancy_grid.h"
#include "engine/field/sample_pruning.h"

#include <ATen/ATen.h>

#include <array>
#include <cstdint>

namespace wsnerf {

struct RenderOptions {
  // Ray interval in units of |direction| (for camera rays with direction z = 1: depth).
  double near = 0.0;
  double far = 1.0;
  // Uniform steps per ray before skipping; step = (far - near) / max_samples_per_ray.
  int max_samples_per_ray = 64;
  // Random offset of the samples per ray (training); off = step midpoints (evaluation).
  bool stratified = false;
  // Skip cells the occupancy grid marks empty (when a grid is passed to Render).
  bool use_occupancy = true;
  // Samples dropped after a no-grad density pass (behind opaque surfaces, too transparent).
  PruneOptions prune;
  // Linear radiance composited behind the ray: rgb += (1 - accumulation) * background.
  std::array<double, 3> background = {0, 0, 0};
  // Training: a uniform random background per ray instead (instant-ngp, nerfacc), so that no
  // colour can be explained by transparency and the geometry turns opaque early; that is also
  // what lets early stopping prune samples behind the surfaces.
  bool random_background = false;
  // Consecutive groups of this many rays share one random background colour. The trainer sets it
  // to the number of virtual cameras: averaged over n independent colours the background would
  // lose n-fold variance, and with it most of the pressure towards opaque geometry.
  int rays_per_background = 1;

  void Check() const;
};

// (far - near) / max_samples_per_ray: the step in units of |d| (the occupancy grid's step_size
// for unit-length directions).
double RenderStepSize(const RenderOptions& options);

struct RenderOutput {
  at::Tensor rgb;           // [R,3] linear radiance (background included)
  at::Tensor depth;         // [R] expected t (units of |d|), not normalized by accumulation
  at::Tensor accumulation;  // [R] sum of weights (opacity)
  int64_t num_samples = 0;         // packed samples evaluated by the field (after pruning)
  int64_t num_marched_samples = 0; // samples the marcher produced (density-only pass)
};

// rays: origins/directions [R,3] float32 (may require grad). occupancy may be null. Stratified
// jitter uses the default generator (seed it for determinism).
RenderOutput Render(RadianceField& field, const Rays& rays, const RenderOptions& options,
                    const OccupancyGrid* occupancy = nullptr);

// Same without gradient, in chunks of chunk_rays (whole test images).
RenderOutput RenderNoGrad(RadianceField& field, const Rays& rays, const RenderOptions& options,
                          const OccupancyGrid* occupancy = nullptr, int64_t chunk_rays = 8192);

}  // namespace wsnerf
