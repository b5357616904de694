#include "datasets/sim3_alignment.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Geometry>

#include <cmath>

#include "core/error.h"

namespace wsnerf {
namespace {

// Residual of one correspondence under x_t = exp(log_s) * R(aa) * x_s + t.
struct PointResidual {
  PointResidual(const Eigen::Vector3d& s, const Eigen::Vector3d& t) : source(s), target(t) {}
  template <typename T>
  bool operator()(const T* const aa, const T* const translation, const T* const log_scale,
                  T* residual) const {
    T p[3] = {T(source.x()), T(source.y()), T(source.z())};
    T q[3];
    ceres::AngleAxisRotatePoint(aa, p, q);
    T s = ceres::exp(log_scale[0]);
    for (int k = 0; k < 3; ++k) residual[k] = s * q[k] + translation[k] - T(target[k]);
    return true;
  }
  Eigen::Vector3d source, target;
};

// Rotation-only residual of a camera axis: R * axis_s - axis_t, weighted.
struct AxisResidual {
  AxisResidual(const Eigen::Vector3d& s, const Eigen::Vector3d& t, double w) : source(s), target(t), weight(w) {}
  template <typename T>
  bool operator()(const T* const aa, T* residual) const {
    T p[3] = {T(source.x()), T(source.y()), T(source.z())};
    T q[3];
    ceres::AngleAxisRotatePoint(aa, p, q);
    for (int k = 0; k < 3; ++k) residual[k] = T(weight) * (q[k] - T(target[k]));
    return true;
  }
  Eigen::Vector3d source, target;
  double weight;
};

double RmsSpread(const std::vector<Eigen::Vector3d>& pts) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  double s = 0;
  for (const auto& p : pts) s += (p - mean).squaredNorm();
  return std::sqrt(s / pts.size());
}

double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  // The angle of the relative rotation from its axis-angle form: acos of the trace loses half
  // the digits at the small angles a good pose estimate has.
  return Eigen::AngleAxisd(Eigen::Matrix3d(a.transpose() * b)).angle() * 180.0 / EIGEN_PI;
}

}  // namespace

Eigen::Matrix4d Sim3::ApplyToPose(const Eigen::Matrix4d& world_from_camera) const {
  Eigen::Matrix4d out = Eigen::Matrix4d::Identity();
  out.block<3, 3>(0, 0) = rotation * world_from_camera.block<3, 3>(0, 0);
  out.block<3, 1>(0, 3) = Apply(world_from_camera.block<3, 1>(0, 3));
  return out;
}

Sim3 Sim3::Inverse() const {
  Sim3 inv;
  inv.scale = 1.0 / scale;
  inv.rotation = rotation.transpose();
  inv.translation = -inv.scale * (inv.rotation * translation);
  return inv;
}

void Sim3AlignmentOptions::Check() const {
  WSNERF_USER_CHECK(max_iterations >= 0, "sim3: max_iterations must be >= 0");
  WSNERF_USER_CHECK(std::isfinite(huber_delta), "sim3: huber_delta must be finite");
}

Sim3 UmeyamaSim3(const std::vector<Eigen::Vector3d>& source,
                 const std::vector<Eigen::Vector3d>& target) {
  WSNERF_USER_CHECK(source.size() == target.size() && source.size() >= 3,
                    "sim3: need >= 3 corresponding points (got ", source.size(), ")");
  // Eigen::umeyama does not detect the degenerate cases: without spread in the source the scale
  // divides by zero, without spread in the target it is 0 and the rotation cannot be recovered.
  WSNERF_USER_CHECK(RmsSpread(source) > 1e-9, "sim3: source points are all identical");
  WSNERF_USER_CHECK(RmsSpread(target) > 1e-9, "sim3: target points are all identical");
  const Eigen::Index n = static_cast<Eigen::Index>(source.size());
  Eigen::Matrix3Xd src(3, n), tgt(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    src.col(i) = source[i];
    tgt.col(i) = target[i];
  }
  // The 4x4 similarity [c R, t; 0, 1] (Umeyama 1991, with the reflection fix).
  const Eigen::Matrix4d m = Eigen::umeyama(src, tgt, /*with_scaling=*/true);
  const Eigen::Matrix3d scaled_rotation = m.topLeftCorner<3, 3>();
  Sim3 out;
  // ||c R||_F = c sqrt(3) for a rotation R: every column weighs the same.
  out.scale = scaled_rotation.norm() / std::sqrt(3.0);
  out.rotation = scaled_rotation / out.scale;
  out.translation = m.topRightCorner<3, 1>();
  return out;
}

Sim3 AlignCameras(const std::vector<Camera>& source, const std::vector<Camera>& target,
                  const Sim3AlignmentOptions& options) {
  options.Check();
  WSNERF_USER_CHECK(source.size() == target.size(), "sim3: ", source.size(), " source cameras vs ",
                    target.size(), " target cameras");
  WSNERF_USER_CHECK(source.size() >= 3, "sim3: need at least 3 cameras to align (got ", source.size(), ")");
  std::vector<Eigen::Vector3d> src, tgt;
  for (size_t i = 0; i < source.size(); ++i) {
    src.push_back(source[i].Center());
    tgt.push_back(target[i].Center());
  }
  Sim3 init = UmeyamaSim3(src, tgt);
  const double spread = std::max(RmsSpread(tgt), 1e-9);
  const double delta = options.huber_delta > 0 ? options.huber_delta : 0.01 * spread;

  Eigen::AngleAxisd aa0(init.rotation);
  double aa[3] = {aa0.axis().x() * aa0.angle(), aa0.axis().y() * aa0.angle(), aa0.axis().z() * aa0.angle()};
  double t[3] = {init.translation.x(), init.translation.y(), init.translation.z()};
  double log_s[1] = {std::log(init.scale)};
  ceres::Problem problem;
  for (size_t i = 0; i < src.size(); ++i) {
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<PointResidual, 3, 3, 3, 1>(new PointResidual(src[i], tgt[i])),
        new ceres::HuberLoss(delta), aa, t, log_s);
    if (options.use_rotations) {
      const Eigen::Matrix3d rs = source[i].Rotation(), rt = target[i].Rotation();
      for (int k = 0; k < 3; ++k) {
        problem.AddResidualBlock(
            new ceres::AutoDiffCostFunction<AxisResidual, 3, 3>(
                new AxisResidual(rs.col(k), rt.col(k), spread)),
            new ceres::HuberLoss(delta), aa);
      }
    }
  }
  if (options.max_iterations > 0) {
    ceres::Solver::Options so;
    so.max_num_iterations = options.max_iterations;
    so.linear_solver_type = ceres::DENSE_QR;
    so.function_tolerance = 1e-14;
    so.parameter_tolerance = 1e-14;
    so.gradient_tolerance = 1e-16;
    so.num_threads = 1;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
  }
  Sim3 out;
  Eigen::Vector3d w(aa[0], aa[1], aa[2]);
  double angle = w.norm();
  out.rotation = angle < 1e-15 ? Eigen::Matrix3d::Identity()
                               : Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
  out.translation = Eigen::Vector3d(t[0], t[1], t[2]);
  out.scale = std::exp(log_s[0]);
  return out;
}

PoseErrors ComputePoseErrors(const std::vector<Camera>& source, const std::vector<Camera>& target,
                             const Sim3& target_from_source) {
  WSNERF_USER_CHECK(source.size() == target.size(), "pose errors: camera counts differ");
  PoseErrors e;
  e.count = static_cast<int>(source.size());
  if (source.empty()) return e;
  double sq = 0, rot = 0;
  for (size_t i = 0; i < source.size(); ++i) {
    Eigen::Matrix4d aligned = target_from_source.ApplyToPose(source[i].world_from_camera);
    double d = (aligned.block<3, 1>(0, 3) - target[i].Center()).norm();
    sq += d * d;
    e.ate_max = std::max(e.ate_max, d);
    double a = RotationAngleDeg(aligned.block<3, 3>(0, 0), target[i].Rotation());
    rot += a;
    e.rotation_max_deg = std::max(e.rotation_max_deg, a);
  }
  e.ate_rmse = std::sqrt(sq / source.size());
  e.rotation_mean_deg = rot / source.size();
  return e;
}

}  // namespace wsnerf
