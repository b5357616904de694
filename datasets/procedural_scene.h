#pragma once
// Seeded procedural indoor scenes (SPEC 3.2): a closed room with textured walls, floor and ceiling,
// 6-20 objects (boxes, spheres, cylinders, tori) with rich procedural textures (value noise,
// checkers, stripes, glyph-like patterns, so that SIFT finds features), Lambertian + a little
// Blinn-Phong specular, 1-2 spherical area lights (soft shadows, visible as bright emitters),
// and the LLFF-like forward-facing rig. World axes follow OpenCV: x right, y down, z forward
// from the rig; the floor is the plane y = floor_y > 0.

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/json_config.h"

namespace wsnerf {

enum class TextureType { kNoise, kCheckers, kStripes, kGlyphs };
std::string TextureTypeName(TextureType type);

struct Material {
  TextureType texture = TextureType::kNoise;
  Eigen::Vector3d color_a{0.5, 0.5, 0.5}, color_b{0.2, 0.2, 0.2}, color_c{0.8, 0.8, 0.8};
  double scale = 4.0;      // pattern cells per scene unit
  double specular = 0.05;  // Blinn-Phong weight
  double shininess = 32;
  uint32_t pattern_seed = 0;
};

enum class ShapeType { kBox, kSphere, kCylinder, kTorus };
std::string ShapeTypeName(ShapeType type);

struct Shape {
  ShapeType type = ShapeType::kSphere;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Matrix3d world_from_local = Eigen::Matrix3d::Identity();
  // box: half extents; sphere: (r, -, -); cylinder (axis local y): (r, half height, -);
  // torus (axis local y): (major R, minor r, -).
  Eigen::Vector3d size{0.3, 0.3, 0.3};
  double bound_radius = 0.5;  // bounding sphere about center
  Material material;
};

// Axis-aligned room plane: points with coordinate[axis] == offset; normal points inside.
struct RoomPlane {
  int axis = 1;
  double offset = 0;
  Eigen::Vector3d normal{0, -1, 0};
  Material material;
};

struct Light {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double radius = 0.2;                      // spherical area light: soft shadows
  Eigen::Vector3d intensity{1, 1, 1};       // radiant intensity (irradiance * d^2 at normal incidence)
  Eigen::Vector3d emitted_radiance{4, 4, 4};  // what a camera ray hitting the light sees
};

struct ProceduralScene {
  uint64_t seed = 0;
  double half_width = 2.5, floor_y = 1.2, ceiling_y = -1.6, back_z = 6.0, front_z = -2.0;
  std::vector<RoomPlane> planes;
  std::vector<Shape> shapes;
  std::vector<Light> lights;
  Eigen::Vector3d ambient{0.08, 0.08, 0.08};  // constant ambient irradiance (stands in for bounces)
  Eigen::Vector3d look_at{0, 0.3, 3.5};       // rig target
  double exposure = 1.0;                      // set by the generator (auto exposure)
};

struct ProceduralSceneOptions {
  int min_objects = 6;   // inclusive range of the object count
  int max_objects = 20;
  int min_lights = 1;
  int max_lights = 2;
  double light_power = 1.0;  // multiplies the light intensities (SB: brighter, more saturation)
  void Check() const;
};

ProceduralScene MakeProceduralScene(uint64_t seed, const ProceduralSceneOptions& options = {});
// Everything needed to reproduce the scene, for generator.json.
Json ProceduralSceneJson(const ProceduralScene& scene);

// LLFF-like forward-facing rig: num_views poses on a jittered grid (7 columns, rows as needed,
// row-major) in the plane z ~ 0, each looking at scene.look_at (+ a small jitter); horizontal
// field of view ~ 60 degrees, fx = fy, principal point at the image centre.
std::vector<Camera> MakeForwardFacingRig(const ProceduralScene& scene, uint64_t seed, int width,
                                         int height, int num_views);

// Procedural albedo at 2D pattern coordinates (exposed for tests).
Eigen::Vector3d EvalTexture(const Material& material, double u, double v);

}  // namespace wsnerf
