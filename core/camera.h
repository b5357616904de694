#pragma once
// Pinhole camera with optional OpenCV radial-tangential distortion. Poses are world_from_camera
// in OpenCV axes (x right, y down, z forward). Every axis convention converter lives here.

#include <ATen/ATen.h>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <vector>

namespace wsnerf {

struct Distortion {
  // OpenCV order k1, k2, p1, p2, k3; all zero = none.
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;
  bool IsZero() const { return k1 == 0 && k2 == 0 && p1 == 0 && p2 == 0 && k3 == 0; }
};

struct Camera {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;
  Distortion distortion;
  Eigen::Matrix4d world_from_camera = Eigen::Matrix4d::Identity();

  // Throws UserError on non-finite or non-positive intrinsics or a non-rigid pose.
  void Check() const;
  Eigen::Matrix3d K() const;
  Eigen::Vector3d Center() const { return world_from_camera.block<3, 1>(0, 3); }
  Eigen::Matrix3d Rotation() const { return world_from_camera.block<3, 3>(0, 0); }
  // Same camera for an image scaled by `factor` (0.5 = half size): intrinsics scale, pose kept.
  Camera Scaled(double factor) const;

  // Pixel (u,v) in pixel units (pixel centres at +0.5) -> normalized camera coordinates, undoing
  // distortion iteratively; and the forward projection of a camera-frame point.
  Eigen::Vector2d PixelToNormalized(const Eigen::Vector2d& pixel) const;
  Eigen::Vector2d Project(const Eigen::Vector3d& point_camera) const;
};

// Ray batch: float32 Nx3 origins and unit directions in world space.
struct Rays {
  at::Tensor origins;
  at::Tensor directions;
  int64_t Size() const { return origins.defined() ? origins.size(0) : 0; }
};

// Rays through pixel centres: pixels is an Nx2 float tensor of (u,v) pixel coordinates (the
// centre of pixel (x,y) is (x+0.5, y+0.5)).
Rays GenerateRays(const Camera& camera, const at::Tensor& pixels);
// All pixels of the image, row-major.
Rays GenerateImageRays(const Camera& camera);
// A patch with top-left pixel (x0,y0) of size w x h, row-major.
Rays GeneratePatchRays(const Camera& camera, int x0, int y0, int w, int h);
// Rays for a camera whose pose is given by world_from_camera as a float tensor 4x4 (so that
// gradients can flow into optimized poses); directions are not normalized by this function.
Rays GenerateRaysWithPose(const Camera& camera, const at::Tensor& pixels,
                          const at::Tensor& world_from_camera);

// --- Axis conventions ---------------------------------------------------------------------
// OpenGL / NeRF / nerfstudio camera axes: x right, y up, z backward.
Eigen::Matrix4d OpenGlFromOpenCv(const Eigen::Matrix4d& world_from_camera_opencv);
Eigen::Matrix4d OpenCvFromOpenGl(const Eigen::Matrix4d& world_from_camera_opengl);
// LLFF poses_bounds.npy columns: a 3x4 [R|t] whose rotation columns are [down, right, backwards].
Eigen::Matrix<double, 3, 4> LlffFromOpenCv(const Eigen::Matrix4d& world_from_camera_opencv);
Eigen::Matrix4d OpenCvFromLlff(const Eigen::Matrix<double, 3, 4>& llff);
// COLMAP stores camera_from_world as a unit quaternion (w,x,y,z) and translation, OpenCV axes.
Eigen::Matrix4d WorldFromCameraFromColmap(const Eigen::Quaterniond& camera_from_world_q,
                                          const Eigen::Vector3d& camera_from_world_t);

// True when the 3x3 block is a rotation (orthonormal, det +1) within tol.
bool IsRotation(const Eigen::Matrix3d& r, double tol = 1e-6);

}  // namespace wsnerf
