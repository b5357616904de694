#include "engine/blur/blur_formation.h"

#include "core/error.h"
#include "core/image.h"

namespace wsnerf {

at::Tensor CameraFrameDirections(const Camera& camera, const at::Tensor& pixels) {
  at::Tensor px = pixels.to(at::kFloat).contiguous();
  const int64_t n = px.size(0);
  if (camera.distortion.IsZero()) {
    at::Tensor x = (px.select(1, 0) - static_cast<float>(camera.cx)) / static_cast<float>(camera.fx);
    at::Tensor y = (px.select(1, 1) - static_cast<float>(camera.cy)) / static_cast<float>(camera.fy);
    return at::stack({x, y, at::ones_like(x)}, 1);
  }
  at::Tensor out = at::empty({n, 3}, at::kFloat);
  const float* p = px.data_ptr<float>();
  float* o = out.data_ptr<float>();
  for (int64_t i = 0; i < n; ++i) {
    Eigen::Vector2d xy = camera.PixelToNormalized(Eigen::Vector2d(p[2 * i], p[2 * i + 1]));
    o[3 * i] = static_cast<float>(xy.x());
    o[3 * i + 1] = static_cast<float>(xy.y());
    o[3 * i + 2] = 1.0f;
  }
  return out;
}

Rays CameraRays(const Camera& camera, const Eigen::Matrix4d& world_from_camera,
                const at::Tensor& pixels) {
  at::Tensor dirs = CameraFrameDirections(camera, pixels);  // [N,3]
  at::Tensor r = at::empty({3, 3}, at::kFloat), t = at::empty({3}, at::kFloat);
  for (int i = 0; i < 3; ++i) {
    t[i] = static_cast<float>(world_from_camera(i, 3));
    for (int j = 0; j < 3; ++j) r[i][j] = static_cast<float>(world_from_camera(i, j));
  }
  Rays rays;
  rays.directions = at::matmul(dirs, r.t()).contiguous();
  rays.origins = t.unsqueeze(0).expand({dirs.size(0), 3}).contiguous();
  return rays;
}

TrainingCameras::TrainingCameras(std::vector<Camera> cameras) : cameras_(std::move(cameras)) {
  WSNERF_CHECK(!cameras_.empty(), "no training cameras");
  poses_ = at::empty({Size(), 4, 4}, at::kFloat);
  for (int i = 0; i < Size(); ++i) {
    const Eigen::Matrix4d& m = cameras_[i].world_from_camera;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) poses_[i][r][c] = static_cast<float>(m(r, c));
  }
}

namespace {

// World rays of patch-major pixels for per-patch virtual poses: rotation [P,n,3,3] and origin
// [P,n,3]; dirs [P,R,3] camera-frame directions. Output rays [P*R*n, 3] ray-major.
Rays CastRays(const at::Tensor& rotation, const at::Tensor& origin, const at::Tensor& dirs) {
  const int64_t p = dirs.size(0), r = dirs.size(1), n = rotation.size(1);
  at::Tensor d = at::einsum("pkij,prj->prki", {rotation, dirs});  // [P,R,n,3]
  at::Tensor o = origin.unsqueeze(1).expand({p, r, n, 3});
  Rays rays;
  rays.origins = o.reshape({p * r * n, 3});
  rays.directions = d.reshape({p * r * n, 3});
  return rays;
}

// Virtual poses world_from_virtual = world_from_camera * camera_from_virtual for views [P].
void VirtualPoses(const TrainingCameras& cameras, const CameraTrajectories* trajectories,
                  const at::Tensor& slots, at::Tensor* rotation, at::Tensor* origin) {
  at::Tensor base = cameras.poses().index_select(0, slots);  // [P,4,4]
  at::Tensor base_r = base.narrow(1, 0, 3).narrow(2, 0, 3);  // [P,3,3]
  at::Tensor base_t = base.narrow(1, 0, 3).select(2, 3);     // [P,3]
  if (trajectories == nullptr) {
    *rotation = base_r.unsqueeze(1);  // [P,1,3,3]
    *origin = base_t.unsqueeze(1);    // [P,1,3]
    return;
  }
  at::Tensor q, t;
  trajectories->VirtualOffsets(slots, &q, &t);  // [P,n,4], [P,n,3]
  at::Tensor offset_r = QuatToRotationMatrix(q);  // [P,n,3,3]
  *rotation = at::matmul(base_r.unsqueeze(1), offset_r);
  *origin = at::matmul(base_r.unsqueeze(1), t.unsqueeze(-1)).squeeze(-1) + base_t.unsqueeze(1);
}

}  // namespace

at::Tensor BatchCameraFrameDirections(const PatchBatch& batch, const TrainingCameras& cameras) {
  const int64_t p = batch.NumPatches();
  const int64_t per_patch = static_cast<int64_t>(batch.patch_size) * batch.patch_size;
  const at::Tensor pixels = batch.pixels.to(at::kFloat).contiguous();
  WSNERF_CHECK(pixels.dim() == 2 && pixels.size(0) == p * per_patch && pixels.size(1) == 2,
               "BatchCameraFrameDirections: pixels must be [", p * per_patch, ",2], got ",
               pixels.sizes());
  at::Tensor out = at::empty({p, per_patch, 3}, at::kFloat);
  const float* in = pixels.data_ptr<float>();
  float* o = out.data_ptr<float>();
  // CameraFrameDirections per patch, without its tensor ops per patch (the same float
  // operations, so the same bits).
  for (int64_t i = 0; i < p; ++i) {
    const Camera& camera = cameras.camera(batch.slots[i]);
    const bool pinhole = camera.distortion.IsZero();
    const float cx = static_cast<float>(camera.cx), cy = static_cast<float>(camera.cy);
    const float fx = static_cast<float>(camera.fx), fy = static_cast<float>(camera.fy);
    for (int64_t j = 0; j < per_patch; ++j, in += 2, o += 3) {
      if (pinhole) {
        o[0] = (in[0] - cx) / fx;
        o[1] = (in[1] - cy) / fy;
      } else {
        const Eigen::Vector2d xy = camera.PixelToNormalized(Eigen::Vector2d(in[0], in[1]));
        o[0] = static_cast<float>(xy.x());
        o[1] = static_cast<float>(xy.y());
      }
      o[2] = 1.0f;
    }
  }
  return out;
}

Rays MakeBatchRays(const PatchBatch& batch, const TrainingCameras& cameras,
                   const CameraTrajectories* trajectories) {
  at::Tensor slots = at::tensor(std::vector<int64_t>(batch.slots.begin(), batch.slots.end()),
                                at::kLong);
  at::Tensor rotation, origin;
  VirtualPoses(cameras, trajectories, slots, &rotation, &origin);
  return CastRays(rotation, origin, BatchCameraFrameDirections(batch, cameras));
}

Rays ConcatRays(const Rays& a, const Rays& b) {
  Rays rays;
  rays.origins = at::cat({a.origins, b.origins}, 0);
  rays.directions = at::cat({a.directions, b.directions}, 0);
  return rays;
}

Rays MakeSlotRays(const TrainingCameras& cameras, const CameraTrajectories* trajectories,
                  int slot, int k, const at::Tensor& pixels) {
  at::NoGradGuard no_grad;
  at::Tensor dirs = CameraFrameDirections(cameras.camera(slot), pixels).unsqueeze(0);
  at::Tensor slots = at::full({1}, slot, at::kLong);
  at::Tensor rotation, origin;
  VirtualPoses(cameras, k >= 0 ? trajectories : nullptr, slots, &rotation, &origin);
  if (k >= 0 && trajectories != nullptr) {
    rotation = rotation.narrow(1, k, 1);
    origin = origin.narrow(1, k, 1);
  }
  Rays rays = CastRays(rotation, origin, dirs);
  rays.origins = rays.origins.contiguous();
  rays.directions = rays.directions.contiguous();
  return rays;
}

at::Tensor MeanOverVirtualCameras(const at::Tensor& linear, int n) {
  if (n == 1) return linear;
  return linear.view({-1, n, linear.size(-1)}).mean(1);
}

at::Tensor SelectVirtualCamera(const at::Tensor& linear, int n, int k) {
  if (n == 1) return linear;
  return linear.view({-1, n, linear.size(-1)}).select(1, k);
}

at::Tensor EncodeSrgbForLoss(const at::Tensor& linear) {
  return LinearToSrgb(linear.clamp(1e-6, 1.0));
}

}  // namespace wsnerf
