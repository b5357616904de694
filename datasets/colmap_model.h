#pragma once
// COLMAP sparse models: cameras, images, points3D in the binary (.bin) and text (.txt) formats
// of COLMAP 3.x. Supported camera models: SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/camera.h"

namespace wsnerf {

struct ColmapCamera {
  uint32_t camera_id = 0;
  std::string model;            // "SIMPLE_PINHOLE", "PINHOLE", ...
  uint64_t width = 0, height = 0;
  std::vector<double> params;   // COLMAP order for the model
};

struct ColmapImage {
  uint32_t image_id = 0;
  Eigen::Quaterniond camera_from_world_q = Eigen::Quaterniond::Identity();  // (w,x,y,z)
  Eigen::Vector3d camera_from_world_t = Eigen::Vector3d::Zero();
  uint32_t camera_id = 0;
  std::string name;                          // relative to the image folder
  std::vector<Eigen::Vector2d> points2d;     // keypoint positions
  std::vector<int64_t> point3d_ids;          // -1 = none; same length as points2d
};

struct ColmapPoint3D {
  uint64_t point3d_id = 0;
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  uint8_t rgb[3] = {0, 0, 0};
  double error = 0;
  std::vector<std::pair<uint32_t, uint32_t>> track;  // (image_id, point2d_idx)
};

struct ColmapModel {
  std::map<uint32_t, ColmapCamera> cameras;
  std::map<uint32_t, ColmapImage> images;
  std::map<uint64_t, ColmapPoint3D> points3d;
};

// Reads dir/{cameras,images,points3D}.bin, or the .txt files when the .bin are absent. Validates
// counts, model names and parameter counts, unit quaternions, finite values and references
// between the files; a truncated or hostile file throws FileError naming it.
ColmapModel ReadColmapModel(const std::string& dir);
// Writes the three files (atomic each) in binary or text form; creates dir.
void WriteColmapModel(const std::string& dir, const ColmapModel& model, bool binary);

// Our Camera (intrinsics, distortion and world_from_camera) of one registered image.
Camera ColmapImageCamera(const ColmapModel& model, const ColmapImage& image);
// The inverse: a COLMAP camera for a Camera's intrinsics (PINHOLE, or OPENCV with distortion).
ColmapCamera ColmapCameraFromCamera(const Camera& camera, uint32_t camera_id);
// camera_from_world of a Camera in COLMAP's (q, t) form.
void ColmapPoseFromCamera(const Camera& camera, Eigen::Quaterniond* q, Eigen::Vector3d* t);

// Per-image depth bounds the way LLFF's imgs2poses computes them: 0.1 and 99.9 percentiles of
// the depths of the points each image sees (near clamped > 0). Images without points get the
// bounds over all images. Result in the order of `image_ids`.
void ColmapDepthBounds(const ColmapModel& model, const std::vector<uint32_t>& image_ids,
                       std::vector<double>* near, std::vector<double>* far);

}  // namespace wsnerf
