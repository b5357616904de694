#include "datasets/blur_synthesis.h"

#include <Eigen/Geometry>

#include <cmath>
#include <numeric>

#include "core/error.h"
#include "datasets/random_utils.h"

namespace wsnerf {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Matrix3d ExpSo3(const Eigen::Vector3d& w) {
  double angle = w.norm();
  if (angle < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

Json Vec(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

Eigen::Vector3d RandomUnit(std::mt19937_64& rng) {
  Eigen::Vector3d v(internal::Normal(rng, 0, 1), internal::Normal(rng, 0, 1),
                    internal::Normal(rng, 0, 1));
  double n = v.norm();
  return n > 1e-12 ? Eigen::Vector3d(v / n) : Eigen::Vector3d(Eigen::Vector3d::UnitX());
}

}  // namespace

Json MotionTrajectory::ToJson() const {
  return Json{{"rotation", Vec(rotation)},
              {"translation", Vec(translation)},
              {"rotation_curve", Vec(rotation_curve)},
              {"translation_curve", Vec(translation_curve)},
              {"blur_pixels", blur_pixels},
              {"direction_rad", direction_rad}};
}

Json DefocusParams::ToJson() const {
  return Json{{"focus_distance", focus_distance},
              {"aperture_radius", aperture_radius},
              {"coc_pixels", coc_pixels}};
}

void MotionSamplerOptions::Check() const {
  WSNERF_USER_CHECK(min_blur_fraction >= 0 && min_blur_fraction <= max_blur_fraction &&
                        max_blur_fraction < 0.5,
                    "motion blur: need 0 <= min_blur_fraction <= max_blur_fraction < 0.5");
  WSNERF_USER_CHECK(max_curve >= 0 && max_curve <= 2, "motion blur: max_curve must be in [0, 2]");
}

std::vector<Eigen::Matrix4d> MotionSubframePoses(const Eigen::Matrix4d& world_from_camera,
                                                 const MotionTrajectory& tr, int count) {
  WSNERF_USER_CHECK(count >= 1 && count % 2 == 1, "motion blur: sub-frame count ", count,
                    " must be odd (the central sub-frame is the sharp GT)");
  std::vector<Eigen::Matrix4d> poses;
  for (int k = 0; k < count; ++k) {
    double s = count == 1 ? 0.0 : static_cast<double>(k) / (count - 1) - 0.5;
    Eigen::Matrix4d camera_from_sub = Eigen::Matrix4d::Identity();
    camera_from_sub.block<3, 3>(0, 0) = ExpSo3(s * tr.rotation + s * s * tr.rotation_curve);
    camera_from_sub.block<3, 1>(0, 3) = s * tr.translation + s * s * tr.translation_curve;
    if (s == 0.0) camera_from_sub.setIdentity();
    poses.push_back(world_from_camera * camera_from_sub);
  }
  return poses;
}

MotionTrajectory SampleMotionTrajectory(std::mt19937_64& rng, const Camera& camera,
                                        double typical_depth, double direction_rad,
                                        const MotionSamplerOptions& options) {
  options.Check();
  using internal::UniformReal;
  MotionTrajectory tr;
  double fraction = UniformReal(rng, options.min_blur_fraction, options.max_blur_fraction);
  double blur = fraction * camera.width;
  double theta = direction_rad >= 0 ? direction_rad : UniformReal(rng, 0, 2 * kPi);
  double rot_share = UniformReal(rng, 0.3, 0.8);
  double dx = std::cos(theta) * blur, dy = std::sin(theta) * blur;
  const double f = camera.fx;
  // A rotation about the camera y axis by a moves image points by ~ -f*a in x (and about x by b
  // by ~ +f*b in y); a translation t moves a point at depth z by -f*t/z.
  tr.rotation = Eigen::Vector3d(dy * rot_share / f, -dx * rot_share / f,
                                UniformReal(rng, -1, 1) * 0.3 * blur / (0.5 * camera.width));
  tr.translation = Eigen::Vector3d(-dx * (1 - rot_share) * typical_depth / f,
                                   -dy * (1 - rot_share) * typical_depth / f,
                                   UniformReal(rng, -0.02, 0.02) * typical_depth);
  double curve = UniformReal(rng, 0, options.max_curve);
  tr.rotation_curve = RandomUnit(rng) * tr.rotation.norm() * curve;
  tr.translation_curve = RandomUnit(rng) * tr.translation.norm() * curve;
  tr.blur_pixels = blur;
  tr.direction_rad = theta;
  return tr;
}

std::vector<Eigen::Vector2d> ApertureSamples(int count, double radius) {
  WSNERF_USER_CHECK(count >= 1, "defocus: aperture sample count must be >= 1");
  std::vector<Eigen::Vector2d> points;
  for (int k = 0; k < count; ++k) {
    double r = count == 1 ? 0.0 : radius * std::sqrt((k + 0.5) / count);
    double th = k * 2.399963229728653;
    points.emplace_back(r * std::cos(th), r * std::sin(th));
  }
  return points;
}

std::vector<ExposureSample> MotionSamples(const Eigen::Matrix4d& world_from_camera,
                                        const MotionTrajectory& trajectory, int count) {
  std::vector<ExposureSample> samples;
  for (const Eigen::Matrix4d& pose : MotionSubframePoses(world_from_camera, trajectory, count)) {
    ExposureSample s;
    s.world_from_camera = pose;
    samples.push_back(s);
  }
  return samples;
}

std::vector<ExposureSample> DefocusSamples(const Eigen::Matrix4d& world_from_camera,
                                         const DefocusParams& defocus, int count) {
  WSNERF_USER_CHECK(defocus.focus_distance > 0 && defocus.aperture_radius >= 0,
                    "defocus: focus distance must be > 0 and aperture radius >= 0");
  std::vector<ExposureSample> samples;
  for (const Eigen::Vector2d& p : ApertureSamples(count, defocus.aperture_radius)) {
    ExposureSample s;
    s.world_from_camera = world_from_camera;
    s.lens = p;
    s.focus_distance = defocus.focus_distance;
    samples.push_back(s);
  }
  return samples;
}

std::vector<ExposureSample> MotionDefocusSamples(const Eigen::Matrix4d& world_from_camera,
                                               const MotionTrajectory& trajectory,
                                               const DefocusParams& defocus, int count) {
  std::vector<ExposureSample> samples = MotionSamples(world_from_camera, trajectory, count);
  std::vector<Eigen::Vector2d> lens = ApertureSamples(count, defocus.aperture_radius);
  // Stride permutation: the smallest stride > count/3 coprime with count.
  int stride = std::max(1, count / 3 + 1);
  while (std::gcd(stride, count) != 1) ++stride;
  for (int k = 0; k < count; ++k) {
    samples[k].lens = lens[(static_cast<int64_t>(k) * stride) % count];
    samples[k].focus_distance = defocus.focus_distance;
  }
  return samples;
}

}  // namespace wsnerf
