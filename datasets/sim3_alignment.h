#pragma once
// Robust similarity alignment of estimated camera centres to ground truth, solved with Ceres
// (Huber loss) from a closed-form Umeyama start; and the pose error figures reported by
// `wsnerf colmap --gt` (ATE = RMSE of aligned camera centres, mean rotation error).

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <vector>

#include "core/camera.h"

namespace wsnerf {

// x_target = scale * rotation * x_source + translation.
struct Sim3 {
  double scale = 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Vector3d Apply(const Eigen::Vector3d& x) const { return scale * rotation * x + translation; }
  // Pose of a camera moved into the target frame (rotation composed, centre mapped).
  Eigen::Matrix4d ApplyToPose(const Eigen::Matrix4d& world_from_camera) const;
  Sim3 Inverse() const;
};

struct Sim3AlignmentOptions {
  // Huber loss threshold in target units; <= 0 picks 0.01 * RMS spread of the target points.
  double huber_delta = -1.0;
  // Ceres iterations after the Umeyama start.
  int max_iterations = 200;
  // Also use the rotations: each camera contributes its three axis directions (scaled by the
  // target spread) as extra correspondences, so that 2-3 cameras suffice.
  bool use_rotations = true;
  void Check() const;
};

// Closed-form least squares (Umeyama 1991, Eigen::umeyama): target ~ scale R source + t.
// Needs >= 3 non-collinear points; UserError with fewer, or when the source or the target
// points are all identical.
Sim3 UmeyamaSim3(const std::vector<Eigen::Vector3d>& source,
                 const std::vector<Eigen::Vector3d>& target);

// Robust fit of source cameras to target cameras (same order). UserError with fewer than 3.
Sim3 AlignCameras(const std::vector<Camera>& source, const std::vector<Camera>& target,
                  const Sim3AlignmentOptions& options = {});

struct PoseErrors {
  double ate_rmse = 0;           // RMSE of aligned centres, target units
  double rotation_mean_deg = 0;  // mean geodesic angle between aligned and target rotations
  double rotation_max_deg = 0;
  double ate_max = 0;
  int count = 0;
};
PoseErrors ComputePoseErrors(const std::vector<Camera>& source, const std::vector<Camera>& target,
                             const Sim3& target_from_source);

}  // namespace wsnerf
