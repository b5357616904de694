#pragma once
// Ray batches of the training cameras and the BAD-NeRF image formation (SPEC section 5 "Blur
// formation"): the rays of a patch batch are cast from the n virtual cameras of each view's
// exposure trajectory (all of them in one batch, ray-major: ray r of virtual camera k is row
// r * n + k), a blurry pixel is the mean of its n renders in LINEAR radiance, encoded to sRGB
// afterwards; the sharp estimate is the render of the middle virtual camera. Without a blur
// model (nerf, sharp-oracle) n = 1 at the given pose.

#include <ATen/ATen.h>

#include <vector>

#include "core/camera.h"
#include "engine/blur/camera_trajectory.h"
#include "engine/field/patch_sampler.h"

namespace wsnerf {

// Camera-frame ray directions (x_n, y_n, 1) of pixel centres [N,2] (distortion undone).
at::Tensor CameraFrameDirections(const Camera& camera, const at::Tensor& pixels);
// Rays through pixel centres [N,2] of `camera` posed at world_from_camera (directions with
// camera-frame z = 1, as the training rays, so near/far are depths).
Rays CameraRays(const Camera& camera, const Eigen::Matrix4d& world_from_camera,
                const at::Tensor& pixels);

// The training cameras: one per slot of the patch sampler.
class TrainingCameras {
 public:
  TrainingCameras() = default;
  explicit TrainingCameras(std::vector<Camera> cameras);
  int Size() const { return static_cast<int>(cameras_.size()); }
  const Camera& camera(int slot) const { return cameras_.at(slot); }
  // world_from_camera of all slots, float32 [V,4,4].
  const at::Tensor& poses() const { return poses_; }

 private:
  std::vector<Camera> cameras_;
  at::Tensor poses_;
};

// Camera-frame directions of a batch's pixels, [P, s*s, 3] (CameraFrameDirections of each patch's
// slot).
at::Tensor BatchCameraFrameDirections(const PatchBatch& batch, const TrainingCameras& cameras);

// Rays of a batch: with trajectories, n = num_virtual_cameras rays per pixel (ray-major);
// without, one ray per pixel at the given pose. Gradients flow into the trajectory offsets.
Rays MakeBatchRays(const PatchBatch& batch, const TrainingCameras& cameras,
                   const CameraTrajectories* trajectories);

// a's rays, then b's (a step's patches and scatter patches, rendered in one call).
Rays ConcatRays(const Rays& a, const Rays& b);

// Rays of pixels [N,2] of one slot seen from virtual camera k (k < 0: the given pose). No grad.
Rays MakeSlotRays(const TrainingCameras& cameras, const CameraTrajectories* trajectories,
                  int slot, int k, const at::Tensor& pixels);

// [N*n,3] linear renders (ray-major) -> [N,3] mean over the n virtual cameras.
at::Tensor MeanOverVirtualCameras(const at::Tensor& linear, int n);
// [N*n,3] -> [N,3] render of virtual camera k.
at::Tensor SelectVirtualCamera(const at::Tensor& linear, int n, int k);
// Differentiable sRGB encoding for losses: clamped to [1e-6, 1] first so that the curve's
// infinite slope at 0 never produces a NaN gradient.
at::Tensor EncodeSrgbForLoss(const at::Tensor& linear);

}  // namespace wsnerf
