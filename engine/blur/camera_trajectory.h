#pragma once
// BAD-NeRF camera trajectories during the exposure (SPEC section 5 "Blur formation", notes
// deepdeblurrf.md 5.2): per training view, control poses as offsets camera_from_virtual around
// the view's initial pose, each a 6-vector (rotation vector, translation). Virtual camera k of n
// sits at time u_k = k / (n - 1). "linear": two control poses (start, end), translation
// interpolated linearly and rotation by quaternion slerp q0 * exp(u log(q0^-1 q1)) (a split R/t
// interpolation, as the original code). "cubic": uniform cubic B-spline over four control poses
// (cumulative form for rotation). Everything is ATen arithmetic, so gradients flow into the
// offsets; the quaternion exp/log use Taylor branches near zero so that zero offsets have finite
// gradients.

#include <ATen/ATen.h>

#include <cstdint>
#include <string>
#include "core/enum_names.h"

namespace wsnerf {

enum class TrajectoryModel {
  kLinear,  // "linear": start and end poses (BAD-NeRF's default)
  kCubic,   // "cubic": uniform cubic B-spline over 4 control poses
};
WSNERF_ENUM_NAMES(TrajectoryModel, {
    {TrajectoryModel::kLinear, "linear"}, {TrajectoryModel::kCubic, "cubic"}})
// UserError naming `context` for anything but "linear" or "cubic".
TrajectoryModel ParseTrajectoryModel(const std::string& name,
                                     const std::string& context = "blur.trajectory.model");
const char* TrajectoryModelName(TrajectoryModel model);

struct TrajectoryOptions {
  TrajectoryModel model = TrajectoryModel::kLinear;
  // Virtual cameras per exposure (BAD-NeRF deblur_images = 7).
  int num_virtual_cameras = 7;
  // Standard deviation of the Gaussian noise the offsets start from (nerfstudio Bad-RFs: 1e-5).
  double initial_noise = 1e-5;
  // Keep the middle of every trajectory at the given pose (the offsets' weighted middle is
  // subtracted after every optimizer step). The sharp estimate is then rendered where the view's
  // pose says, as test views are, and the field cannot drift away from the test poses through the
  // shared gauge of all start/end offsets (measured: free offsets with a 4x larger rate fell to
  // 9 dB on the probe view before recovering). false = BAD-NeRF's free start and end poses, which
  // also refine inaccurate poses.
  bool anchor_middle = true;
  void Check() const;
  int NumControlPoses() const { return model == TrajectoryModel::kCubic ? 4 : 2; }
  // The virtual camera whose render is the sharp estimate (BAD-NeRF: n // 2).
  int MiddleIndex() const { return num_virtual_cameras / 2; }
};

// --- Quaternion helpers, (w, x, y, z) in the last dimension ---------------------------------
at::Tensor QuatMultiply(const at::Tensor& a, const at::Tensor& b);
at::Tensor QuatConjugate(const at::Tensor& q);
// Rotation vector (..., 3) -> unit quaternion (..., 4).
at::Tensor QuatFromRotationVector(const at::Tensor& rotation_vector);
// Unit quaternion -> rotation vector on the shortest path (w flipped to >= 0).
at::Tensor QuatToRotationVector(const at::Tensor& q);
// Unit quaternion (..., 4) -> rotation matrix (..., 3, 3).
at::Tensor QuatToRotationMatrix(const at::Tensor& q);

// Interpolated offsets camera_from_virtual for control poses `control` [P, K, 6] (K = 2 or 4)
// at times `u` [n]: rotation quaternions [P, n, 4] and translations [P, n, 3].
void InterpolateTrajectory(TrajectoryModel model, const at::Tensor& control,
                           const at::Tensor& u, at::Tensor* rotation, at::Tensor* translation);

// The trajectories of all training views: one learnable tensor [V, K, 6].
class CameraTrajectories {
 public:
  CameraTrajectories() = default;
  CameraTrajectories(int num_views, const TrajectoryOptions& options, uint64_t seed);
  // The learnable control offsets [V, K, 6] (requires_grad).
  at::Tensor& parameters() { return control_; }
  const at::Tensor& parameters() const { return control_; }
  const TrajectoryOptions& options() const { return options_; }
  // Times u_k of the virtual cameras, float32 [n].
  at::Tensor Times() const;
  // Offsets of the virtual cameras of the given views (int64 [P]): [P, n, 4] and [P, n, 3].
  void VirtualOffsets(const at::Tensor& views, at::Tensor* rotation, at::Tensor* translation) const;
  // Subtracts from every view's control offsets their weighted middle (linear: (1/2, 1/2); cubic:
  // the B-spline weights at u = 1/2, (1, 23, 23, 1)/48): exact for translations and for the
  // linear model's rotations, first order for the cubic model's rotations. No gradient.
  void AnchorMiddle();
  // Offset of one virtual camera k for one view, as a 4x4 camera_from_virtual (double, no grad).
  at::Tensor VirtualOffsetMatrix(int view, int k) const;

 private:
  TrajectoryOptions options_;
  at::Tensor control_;
};

}  // namespace wsnerf
