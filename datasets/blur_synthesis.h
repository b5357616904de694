#pragma once
// Sub-sample sets of the four degradations (SPEC 3.2): 6-DoF motion trajectories (M poses along a
// smooth, optionally curved path centred on the view pose; the central sub-frame is the view
// pose itself, which is the sharp GT), thin-lens defocus (A points on the aperture, GT = the
// pinhole render) and both together (SB).

#include <Eigen/Core>

#include <random>
#include <vector>

#include "core/camera.h"
#include "core/json_config.h"
#include "datasets/ray_tracer.h"

namespace wsnerf {

// Camera-frame motion over the exposure, s in [-1/2, 1/2]:
// camera_from_subframe(s) = [Exp(s*w + s^2*w2) | s*v + s^2*v2].
struct MotionTrajectory {
  Eigen::Vector3d rotation = Eigen::Vector3d::Zero();       // w, axis-angle (rad) over the exposure
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();    // v, scene units over the exposure
  Eigen::Vector3d rotation_curve = Eigen::Vector3d::Zero();     // w2
  Eigen::Vector3d translation_curve = Eigen::Vector3d::Zero();  // v2
  double blur_pixels = 0;     // sampled image-space extent (for the record)
  double direction_rad = 0;   // sampled image-space direction
  Json ToJson() const;
};

// world_from_camera of each of `count` sub-frames (count odd: the middle one is the view pose).
std::vector<Eigen::Matrix4d> MotionSubframePoses(const Eigen::Matrix4d& world_from_camera,
                                                 const MotionTrajectory& trajectory, int count);

struct MotionSamplerOptions {
  double min_blur_fraction = 0.015;  // blur extent as a fraction of the image width
  double max_blur_fraction = 0.05;
  double max_curve = 0.5;            // curvature terms up to this fraction of the linear ones
  void Check() const;
};
// Samples a trajectory whose image-space extent is blur_fraction*width pixels at depth
// `typical_depth`, split between rotation and translation. direction_rad < 0: random direction;
// otherwise the image-space direction to use (SB's correlated directions).
MotionTrajectory SampleMotionTrajectory(std::mt19937_64& rng, const Camera& camera,
                                        double typical_depth, double direction_rad,
                                        const MotionSamplerOptions& options);

struct DefocusParams {
  double focus_distance = 1.0;    // z-depth of the plane in focus
  double aperture_radius = 0.0;   // scene units
  double coc_pixels = 0;          // sampled circle-of-confusion radius at twice the focus distance
  Json ToJson() const;
};
// Points on a disc of the given radius: a golden-angle spiral (stratified in area).
std::vector<Eigen::Vector2d> ApertureSamples(int count, double radius);

// Sub-sample sets for RenderAverage.
std::vector<ExposureSample> MotionSamples(const Eigen::Matrix4d& world_from_camera,
                                        const MotionTrajectory& trajectory, int count);
std::vector<ExposureSample> DefocusSamples(const Eigen::Matrix4d& world_from_camera,
                                         const DefocusParams& defocus, int count);
// Motion and defocus together: sample k has time k/(count-1) - 1/2 and aperture point
// perm(k) (a stride permutation decorrelating time and lens position).
std::vector<ExposureSample> MotionDefocusSamples(const Eigen::Matrix4d& world_from_camera,
                                               const MotionTrajectory& trajectory,
                                               const DefocusParams& defocus, int count);

}  // namespace wsnerf
