#include "core/camera.h"

#include <cmath>

#include "core/error.h"

namespace wsnerf {
namespace {

Eigen::Vector2d Distort(const Distortion& d, const Eigen::Vector2d& xy) {
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  return {x * radial + 2 * d.p1 * x * y + d.p2 * (r2 + 2 * x * x),
          y * radial + d.p1 * (r2 + 2 * y * y) + 2 * d.p2 * x * y};
}

// Camera-frame ray directions (z = 1) for Nx2 pixel coordinates, float64.
at::Tensor CameraDirections(const Camera& camera, const at::Tensor& pixels) {
  WSNERF_CHECK(pixels.dim() == 2 && pixels.size(1) == 2, "pixels must be Nx2");
  at::Tensor uv = pixels.to(at::kDouble).contiguous();
  const int64_t n = uv.size(0);
  at::Tensor dirs = at::ones({n, 3}, at::kDouble);
  if (camera.distortion.IsZero()) {
    dirs.select(1, 0).copy_((uv.select(1, 0) - camera.cx) / camera.fx);
    dirs.select(1, 1).copy_((uv.select(1, 1) - camera.cy) / camera.fy);
    return dirs;
  }
  const double* p = uv.data_ptr<double>();
  double* out = dirs.data_ptr<double>();
  for (int64_t i = 0; i < n; ++i) {
    const Eigen::Vector2d xy = camera.PixelToNormalized({p[2 * i], p[2 * i + 1]});
    out[3 * i] = xy.x();
    out[3 * i + 1] = xy.y();
  }
  return dirs;
}

at::Tensor EigenToTensor(const Eigen::Matrix3d& m) {
  at::Tensor t = at::empty({3, 3}, at::kDouble);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) t[r][c] = m(r, c);
  return t;
}

at::Tensor PixelGrid(int x0, int y0, int w, int h) {
  at::Tensor xs = at::arange(x0, x0 + w, at::kDouble) + 0.5;
  at::Tensor ys = at::arange(y0, y0 + h, at::kDouble) + 0.5;
  auto grid = at::meshgrid({ys, xs}, "ij");
  return at::stack({grid[1].reshape({-1}), grid[0].reshape({-1})}, 1);
}

}  // namespace

void Camera::Check() const {
  WSNERF_USER_CHECK(std::isfinite(fx) && std::isfinite(fy) && fx > 0 && fy > 0,
                    "camera: focal lengths must be finite and positive (fx=", fx, ", fy=", fy, ")");
  WSNERF_USER_CHECK(std::isfinite(cx) && std::isfinite(cy), "camera: principal point not finite");
  WSNERF_USER_CHECK(width > 0 && height > 0, "camera: size must be positive (", width, "x", height,
                    ")");
  WSNERF_USER_CHECK(world_from_camera.allFinite(), "camera: pose has non-finite entries");
  WSNERF_USER_CHECK(IsRotation(Rotation(), 1e-4), "camera: pose rotation is not a rotation");
  WSNERF_USER_CHECK(world_from_camera.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1)),
                    "camera: pose bottom row must be 0 0 0 1");
}

Eigen::Matrix3d Camera::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

Camera Camera::Scaled(double factor) const {
  Camera c = *this;
  c.fx *= factor;
  c.fy *= factor;
  c.cx *= factor;
  c.cy *= factor;
  c.width = static_cast<int>(std::lround(width * factor));
  c.height = static_cast<int>(std::lround(height * factor));
  return c;
}

Eigen::Vector2d Camera::PixelToNormalized(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d distorted((pixel.x() - cx) / fx, (pixel.y() - cy) / fy);
  if (distortion.IsZero()) return distorted;
  // Fixed-point iteration as in OpenCV's undistortPoints.
  Eigen::Vector2d xy = distorted;
  for (int it = 0; it < 20; ++it) {
    const Eigen::Vector2d error = Distort(distortion, xy) - distorted;
    xy -= error;
    if (error.squaredNorm() < 1e-24) break;
  }
  return xy;
}

Eigen::Vector2d Camera::Project(const Eigen::Vector3d& point_camera) const {
  const Eigen::Vector2d xy = Distort(distortion, point_camera.head<2>() / point_camera.z());
  return {fx * xy.x() + cx, fy * xy.y() + cy};
}

Rays GenerateRays(const Camera& camera, const at::Tensor& pixels) {
  at::Tensor dirs_cam = CameraDirections(camera, pixels);
  at::Tensor rotation = EigenToTensor(camera.Rotation());
  at::Tensor dirs = at::matmul(dirs_cam, rotation.t());
  dirs = dirs / dirs.norm(2, 1, true);
  const Eigen::Vector3d c = camera.Center();
  at::Tensor origin = at::tensor({c.x(), c.y(), c.z()}, at::kDouble);
  return {origin.expand({pixels.size(0), 3}).to(at::kFloat).contiguous(),
          dirs.to(at::kFloat).contiguous()};
}

Rays GenerateImageRays(const Camera& camera) {
  return GenerateRays(camera, PixelGrid(0, 0, camera.width, camera.height));
}

Rays GeneratePatchRays(const Camera& camera, int x0, int y0, int w, int h) {
  return GenerateRays(camera, PixelGrid(x0, y0, w, h));
}

Rays GenerateRaysWithPose(const Camera& camera, const at::Tensor& pixels,
                          const at::Tensor& world_from_camera) {
  WSNERF_CHECK(world_from_camera.dim() == 2 && world_from_camera.size(0) >= 3 &&
                   world_from_camera.size(1) == 4,
               "world_from_camera must be 3x4 or 4x4");
  at::Tensor dirs_cam = CameraDirections(camera, pixels).to(world_from_camera.scalar_type());
  at::Tensor rotation = world_from_camera.slice(0, 0, 3).slice(1, 0, 3);
  at::Tensor translation = world_from_camera.slice(0, 0, 3).select(1, 3);
  at::Tensor dirs = at::matmul(dirs_cam, rotation.t());
  return {translation.unsqueeze(0).expand({pixels.size(0), 3}), dirs};
}

Eigen::Matrix4d OpenGlFromOpenCv(const Eigen::Matrix4d& world_from_camera_opencv) {
  Eigen::Matrix4d flip = Eigen::Vector4d(1, -1, -1, 1).asDiagonal();
  return world_from_camera_opencv * flip;
}

Eigen::Matrix4d OpenCvFromOpenGl(const Eigen::Matrix4d& world_from_camera_opengl) {
  Eigen::Matrix4d flip = Eigen::Vector4d(1, -1, -1, 1).asDiagonal();
  return world_from_camera_opengl * flip;
}

Eigen::Matrix<double, 3, 4> LlffFromOpenCv(const Eigen::Matrix4d& world_from_camera_opencv) {
  const Eigen::Matrix4d& m = world_from_camera_opencv;
  Eigen::Matrix<double, 3, 4> llff;
  llff.col(0) = m.block<3, 1>(0, 1);   // down = +y of OpenCV
  llff.col(1) = m.block<3, 1>(0, 0);   // right = +x
  llff.col(2) = -m.block<3, 1>(0, 2);  // backwards = -z
  llff.col(3) = m.block<3, 1>(0, 3);
  return llff;
}

Eigen::Matrix4d OpenCvFromLlff(const Eigen::Matrix<double, 3, 4>& llff) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.block<3, 1>(0, 0) = llff.col(1);
  m.block<3, 1>(0, 1) = llff.col(0);
  m.block<3, 1>(0, 2) = -llff.col(2);
  m.block<3, 1>(0, 3) = llff.col(3);
  return m;
}

Eigen::Matrix4d WorldFromCameraFromColmap(const Eigen::Quaterniond& camera_from_world_q,
                                          const Eigen::Vector3d& camera_from_world_t) {
  const Eigen::Matrix3d r = camera_from_world_q.normalized().toRotationMatrix();
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.block<3, 3>(0, 0) = r.transpose();
  m.block<3, 1>(0, 3) = -r.transpose() * camera_from_world_t;
  return m;
}

bool IsRotation(const Eigen::Matrix3d& r, double tol) {
  return (r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < tol &&
         std::fabs(r.determinant() - 1.0) < tol;
}

}  // namespace wsnerf
