#pragma once
// Ray marching with empty-space skipping: each ray takes `max_samples` uniform steps in
// t in [near, far] (t measured in units of |direction|: for camera rays with direction z = 1 this
// is depth); a sample is kept when its contracted position lies inside the unit cube and (when a
// grid is given) in an occupied cell. Output is packed: the samples of ray r are the contiguous
// range [ray_offsets[r], ray_offsets[r+1]). Fused CPU kernel (two passes: count, scan, fill;
// at::parallel_for over rays). No gradient: t and dt are constants, positions are formed
// afterwards as o + t d with autograd (renderer.cc).

#include "engine/field/contraction.h"

#include <ATen/ATen.h>

#include <cstdint>

namespace wsnerf {

struct PackedSamples {
  at::Tensor ray_indices;  // int64 [M]
  at::Tensor t;            // float32 [M] midpoint of the step (units of |d|)
  at::Tensor dt;           // float32 [M] step length (units of |d|)
  at::Tensor ray_offsets;  // int64 [R+1]
  int64_t NumSamples() const { return ray_indices.defined() ? ray_indices.size(0) : 0; }
};

struct MarchOptions {
  // Start of the marched interval: ray parameter t in units of |direction| (depth for camera
  // rays with direction z = 1). >= 0: samples behind the origin are never wanted.
  double near = 0;
  // End of the marched interval, same units as near; > near.
  double far = 1;
  // Uniform steps over [near, far] (step = (far - near) / max_samples); the most samples a ray
  // can keep before empty-space skipping. >= 1.
  int max_samples = 64;
  // UserError naming the field when one is out of range (non-finite near/far included).
  void Check() const;
};

// origins, directions: [R,3] float32 (detached). jitter: optional float32 [R] in [0,1)
// (stratified offset of the first step; undefined = 0.5, the step midpoints). occupancy:
// optional uint8 [res^3] (undefined = everything occupied inside the unit cube).
PackedSamples MarchRays(const at::Tensor& origins, const at::Tensor& directions,
                        const MarchOptions& options, const ContractionOptions& contraction,
                        const at::Tensor& jitter, const at::Tensor& occupancy,
                        int occupancy_resolution);

// Plain-libtorch reference (dense [R, max_samples] then masked select); same output.
PackedSamples MarchRaysReference(const at::Tensor& origins, const at::Tensor& directions,
                                 const MarchOptions& options,
                                 const ContractionOptions& contraction, const at::Tensor& jitter,
                                 const at::Tensor& occupancy, int occupancy_resolution);

}  // namespace wsnerf
