#include "datasets/procedural_scene.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "datasets/random_utils.h"

namespace wsnerf {
namespace {

using internal::HashCombine;
using internal::UniformInt;
using internal::UniformReal;

constexpr double kPi = 3.14159265358979323846;

double Hash01(uint64_t seed, int64_t x, int64_t y) {
  uint64_t h = HashCombine(seed, static_cast<uint64_t>(x) * 0x9E3779B1ULL,
                           static_cast<uint64_t>(y) * 0x85EBCA77ULL);
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

double SmoothStep(double t) { return t * t * (3.0 - 2.0 * t); }

// Bilinear value noise on the integer lattice.
double ValueNoise(uint64_t seed, double u, double v) {
  double fu = std::floor(u), fv = std::floor(v);
  int64_t iu = static_cast<int64_t>(fu), iv = static_cast<int64_t>(fv);
  double tu = SmoothStep(u - fu), tv = SmoothStep(v - fv);
  double a = Hash01(seed, iu, iv), b = Hash01(seed, iu + 1, iv);
  double c = Hash01(seed, iu, iv + 1), d = Hash01(seed, iu + 1, iv + 1);
  return (a + (b - a) * tu) + ((c + (d - c) * tu) - (a + (b - a) * tu)) * tv;
}

double Fbm(uint64_t seed, double u, double v, int octaves) {
  double sum = 0, amp = 0.5, norm = 0;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * ValueNoise(seed + o, u, v);
    norm += amp;
    u *= 2.03;
    v *= 2.03;
    amp *= 0.5;
  }
  return sum / norm;
}

Eigen::Vector3d Mix(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double t) {
  return a + (b - a) * t;
}

Eigen::Vector3d RandomColor(std::mt19937_64& rng, double lo, double hi) {
  // A random hue at a random brightness: saturated enough to differ, bounded albedo.
  double h = UniformReal(rng, 0, 6), s = UniformReal(rng, 0.2, 0.8), v = UniformReal(rng, lo, hi);
  double c = v * s, x = c * (1 - std::abs(std::fmod(h, 2.0) - 1)), m = v - c;
  Eigen::Vector3d rgb;
  int sector = static_cast<int>(h);
  switch (sector) {
    case 0: rgb = {c, x, 0}; break;
    case 1: rgb = {x, c, 0}; break;
    case 2: rgb = {0, c, x}; break;
    case 3: rgb = {0, x, c}; break;
    case 4: rgb = {x, 0, c}; break;
    default: rgb = {c, 0, x}; break;
  }
  return rgb + Eigen::Vector3d::Constant(m);
}

Material RandomMaterial(std::mt19937_64& rng, double scale_lo, double scale_hi) {
  Material m;
  m.texture = static_cast<TextureType>(UniformInt(rng, 0, 3));
  m.color_a = RandomColor(rng, 0.55, 0.9);
  m.color_b = RandomColor(rng, 0.05, 0.3);
  m.color_c = RandomColor(rng, 0.3, 0.7);
  m.scale = UniformReal(rng, scale_lo, scale_hi);
  m.specular = UniformReal(rng, 0.0, 0.15);
  m.shininess = UniformReal(rng, 16, 96);
  m.pattern_seed = static_cast<uint32_t>(rng());
  return m;
}

Eigen::Matrix3d RandomRotation(std::mt19937_64& rng, bool upright) {
  double yaw = UniformReal(rng, 0, 2 * kPi);
  Eigen::Matrix3d r = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
  if (!upright) {
    double tilt = UniformReal(rng, 0.3, 1.4);
    r = r * Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitX()).toRotationMatrix();
  }
  return r;
}

Json Vec(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

Json MaterialJson(const Material& m) {
  return Json{{"texture", TextureTypeName(m.texture)}, {"color_a", Vec(m.color_a)},
              {"color_b", Vec(m.color_b)},            {"color_c", Vec(m.color_c)},
              {"scale", m.scale},                     {"specular", m.specular},
              {"shininess", m.shininess},             {"pattern_seed", m.pattern_seed}};
}

}  // namespace

std::string TextureTypeName(TextureType type) {
  switch (type) {
    case TextureType::kNoise: return "noise";
    case TextureType::kCheckers: return "checkers";
    case TextureType::kStripes: return "stripes";
    case TextureType::kGlyphs: return "glyphs";
  }
  return "?";
}

std::string ShapeTypeName(ShapeType type) {
  switch (type) {
    case ShapeType::kBox: return "box";
    case ShapeType::kSphere: return "sphere";
    case ShapeType::kCylinder: return "cylinder";
    case ShapeType::kTorus: return "torus";
  }
  return "?";
}

void ProceduralSceneOptions::Check() const {
  WSNERF_USER_CHECK(min_objects >= 0 && min_objects <= max_objects && max_objects <= 64,
                    "procedural scene: object count range [", min_objects, ",", max_objects,
                    "] must satisfy 0 <= min <= max <= 64");
  WSNERF_USER_CHECK(min_lights >= 1 && min_lights <= max_lights && max_lights <= 4,
                    "procedural scene: light count range must satisfy 1 <= min <= max <= 4");
  WSNERF_USER_CHECK(light_power > 0 && std::isfinite(light_power),
                    "procedural scene: light_power must be positive");
}

Eigen::Vector3d EvalTexture(const Material& m, double u, double v) {
  u *= m.scale;
  v *= m.scale;
  const uint64_t seed = m.pattern_seed;
  // Low-frequency variation shared by every pattern so that no two regions look alike.
  double tint = Fbm(seed ^ 0x51ED27ULL, u * 0.35, v * 0.35, 3);
  Eigen::Vector3d base = m.color_a;
  switch (m.texture) {
    case TextureType::kNoise: {
      double n = Fbm(seed, u * 1.5, v * 1.5, 5);
      double t = std::clamp((n - 0.5) * 2.6 + 0.5, 0.0, 1.0);
      base = Mix(m.color_b, m.color_a, t);
      // Sparse dark speckles: corners for the feature detector.
      if (ValueNoise(seed + 17, u * 6.0, v * 6.0) > 0.8) base = Mix(base, m.color_b, 0.8);
      break;
    }
    case TextureType::kCheckers: {
      int64_t iu = static_cast<int64_t>(std::floor(u)), iv = static_cast<int64_t>(std::floor(v));
      bool odd = ((iu + iv) & 1) != 0;
      double cell = Hash01(seed, iu, iv);
      base = odd ? Mix(m.color_a, m.color_c, cell * 0.5) : Mix(m.color_b, m.color_c, cell * 0.4);
      break;
    }
    case TextureType::kStripes: {
      double warp = Fbm(seed, u * 0.7, v * 0.7, 3) * 2.5;
      double s = std::sin((u + warp) * 2.0 * kPi);
      double fine = std::sin((u + warp) * 9.0 * kPi + v * 1.3);
      base = s > 0.2 ? m.color_a : (s > -0.5 ? m.color_c : m.color_b);
      if (fine > 0.85) base *= 0.45;
      break;
    }
    case TextureType::kGlyphs: {
      // Cells of 6x8 sub-cells; each cell holds a random 5x7 bitmap "glyph" (or a space).
      double gu = u * 1.5, gv = v * 1.2;
      int64_t cu = static_cast<int64_t>(std::floor(gu)), cv = static_cast<int64_t>(std::floor(gv));
      double lu = (gu - std::floor(gu)) * 6.0, lv = (gv - std::floor(gv)) * 8.0;
      int bu = static_cast<int>(lu), bv = static_cast<int>(lv);
      uint64_t glyph = HashCombine(seed, static_cast<uint64_t>(cu), static_cast<uint64_t>(cv));
      bool space = (glyph & 7) == 0;
      bool ink = false;
      if (!space && bu < 5 && bv < 7) ink = ((glyph >> (8 + bv * 5 + bu)) & 1) != 0;
      base = ink ? m.color_b : Mix(m.color_a, m.color_c, 0.3 * Hash01(seed, cv, 7));
      break;
    }
  }
  return (base * (0.75 + 0.5 * tint)).cwiseMin(0.95).cwiseMax(0.02);
}

ProceduralScene MakeProceduralScene(uint64_t seed, const ProceduralSceneOptions& options) {
  options.Check();
  std::mt19937_64 rng(internal::SplitMix64(seed ^ 0xC0FFEEULL));
  ProceduralScene s;
  s.seed = seed;
  s.half_width = UniformReal(rng, 2.2, 3.0);
  s.floor_y = UniformReal(rng, 1.0, 1.4);
  s.ceiling_y = -UniformReal(rng, 1.4, 1.9);
  s.back_z = UniformReal(rng, 5.5, 7.0);
  s.front_z = -2.0;
  // Room: floor, ceiling, back, left, right, front (behind the rig, closes the room).
  struct P { int axis; double offset; Eigen::Vector3d normal; };
  const P planes[] = {{1, s.floor_y, {0, -1, 0}},      {1, s.ceiling_y, {0, 1, 0}},
                      {2, s.back_z, {0, 0, -1}},       {0, -s.half_width, {1, 0, 0}},
                      {0, s.half_width, {-1, 0, 0}},   {2, s.front_z, {0, 0, 1}}};
  for (const P& p : planes) {
    RoomPlane plane;
    plane.axis = p.axis;
    plane.offset = p.offset;
    plane.normal = p.normal;
    plane.material = RandomMaterial(rng, 1.5, 3.5);
    plane.material.specular *= 0.3;
    s.planes.push_back(plane);
  }
  s.look_at = {UniformReal(rng, -0.2, 0.2), UniformReal(rng, 0.1, 0.4), UniformReal(rng, 3.0, 4.0)};

  const int num_objects = UniformInt(rng, options.min_objects, options.max_objects);
  for (int i = 0; i < num_objects; ++i) {
    Shape shape;
    shape.type = static_cast<ShapeType>(UniformInt(rng, 0, 3));
    double extent = UniformReal(rng, 0.2, 0.55);
    bool upright = UniformReal(rng, 0, 1) < 0.7;
    shape.world_from_local = RandomRotation(rng, upright || shape.type == ShapeType::kSphere);
    switch (shape.type) {
      case ShapeType::kBox:
        shape.size = {extent * UniformReal(rng, 0.5, 1.0), extent * UniformReal(rng, 0.5, 1.2),
                      extent * UniformReal(rng, 0.5, 1.0)};
        shape.bound_radius = shape.size.norm();
        break;
      case ShapeType::kSphere:
        shape.size = {extent, 0, 0};
        shape.bound_radius = extent;
        break;
      case ShapeType::kCylinder:
        shape.size = {extent * UniformReal(rng, 0.4, 0.8), extent * UniformReal(rng, 0.6, 1.4), 0};
        shape.bound_radius = std::hypot(shape.size.x(), shape.size.y());
        break;
      case ShapeType::kTorus:
        shape.size = {extent * 0.75, extent * UniformReal(rng, 0.2, 0.35), 0};
        shape.bound_radius = shape.size.x() + shape.size.y();
        break;
    }
    // Depth in the room, lateral position inside the rig's view at that depth (~60 deg fov).
    double z = UniformReal(rng, 2.2, s.back_z - 0.8);
    double lateral = std::min(s.half_width - 0.3, 0.5 * z * 0.9);
    double x = UniformReal(rng, -lateral, lateral);
    double y;
    if (UniformReal(rng, 0, 1) < 0.65) {
      y = s.floor_y - shape.bound_radius;  // resting on (or just touching) the floor
    } else {
      y = UniformReal(rng, s.ceiling_y + 0.6, s.floor_y - shape.bound_radius - 0.2);
    }
    shape.center = {x, y, z};
    shape.material = RandomMaterial(rng, 3.0, 8.0);
    s.shapes.push_back(shape);
  }

  const int num_lights = UniformInt(rng, options.min_lights, options.max_lights);
  for (int i = 0; i < num_lights; ++i) {
    Light light;
    light.position = {UniformReal(rng, -s.half_width + 0.6, s.half_width - 0.6),
                      s.ceiling_y + UniformReal(rng, 0.25, 0.6), UniformReal(rng, 1.0, s.back_z - 1.0)};
    light.radius = UniformReal(rng, 0.12, 0.35);
    Eigen::Vector3d tint{UniformReal(rng, 0.85, 1.0), UniformReal(rng, 0.85, 1.0),
                         UniformReal(rng, 0.8, 1.0)};
    double power = UniformReal(rng, 4.0, 8.0) * options.light_power / num_lights;
    light.intensity = tint * power;
    light.emitted_radiance = tint * UniformReal(rng, 3.0, 6.0);
    s.lights.push_back(light);
  }
  s.ambient = Eigen::Vector3d::Constant(UniformReal(rng, 0.12, 0.2));
  return s;
}

Json ProceduralSceneJson(const ProceduralScene& s) {
  Json j;
  j["seed"] = s.seed;
  j["room"] = {{"half_width", s.half_width}, {"floor_y", s.floor_y}, {"ceiling_y", s.ceiling_y},
               {"back_z", s.back_z},         {"front_z", s.front_z}};
  Json planes = Json::array();
  for (const RoomPlane& p : s.planes) {
    planes.push_back({{"axis", p.axis}, {"offset", p.offset}, {"material", MaterialJson(p.material)}});
  }
  j["planes"] = planes;
  Json shapes = Json::array();
  for (const Shape& sh : s.shapes) {
    Json r = Json::array();
    for (int row = 0; row < 3; ++row) {
      r.push_back(Json::array({sh.world_from_local(row, 0), sh.world_from_local(row, 1),
                               sh.world_from_local(row, 2)}));
    }
    shapes.push_back({{"type", ShapeTypeName(sh.type)}, {"center", Vec(sh.center)},
                      {"size", Vec(sh.size)}, {"world_from_local", r},
                      {"material", MaterialJson(sh.material)}});
  }
  j["objects"] = shapes;
  Json lights = Json::array();
  for (const Light& l : s.lights) {
    lights.push_back({{"position", Vec(l.position)}, {"radius", l.radius},
                      {"intensity", Vec(l.intensity)}, {"emitted_radiance", Vec(l.emitted_radiance)}});
  }
  j["lights"] = lights;
  j["ambient"] = Vec(s.ambient);
  j["look_at"] = Vec(s.look_at);
  j["exposure"] = s.exposure;
  return j;
}

std::vector<Camera> MakeForwardFacingRig(const ProceduralScene& scene, uint64_t seed, int width,
                                         int height, int num_views) {
  WSNERF_USER_CHECK(num_views >= 1 && width >= 8 && height >= 8, "rig: bad size or view count");
  std::mt19937_64 rng(internal::SplitMix64(seed ^ 0x816ULL));
  const int cols = 7;
  const int rows = (num_views + cols - 1) / cols;
  const double fov_x = 60.0 * kPi / 180.0;
  const double focal = 0.5 * width / std::tan(0.5 * fov_x);
  // Baseline: ~ +-0.35 x +-0.2 units, i.e. ~10% of the target distance (LLFF-like).
  const double span_x = 0.7, span_y = 0.4;
  std::vector<Camera> cameras;
  for (int i = 0; i < num_views; ++i) {
    int r = i / cols, c = i % cols;
    double gx = cols > 1 ? (c / double(cols - 1) - 0.5) * span_x : 0.0;
    double gy = rows > 1 ? (r / double(rows - 1) - 0.5) * span_y : 0.0;
    gx += UniformReal(rng, -0.25, 0.25) * span_x / cols;
    gy += UniformReal(rng, -0.25, 0.25) * span_y / std::max(rows, 1);
    double gz = UniformReal(rng, -0.05, 0.05);
    Eigen::Vector3d center{gx, gy, gz};
    Eigen::Vector3d target = scene.look_at + Eigen::Vector3d{UniformReal(rng, -0.05, 0.05),
                                                             UniformReal(rng, -0.05, 0.05), 0.0};
    Eigen::Vector3d z = (target - center).normalized();
    Eigen::Vector3d down{0, 1, 0};
    Eigen::Vector3d x = down.cross(z).normalized();  // right = down x forward
    Eigen::Vector3d y = z.cross(x);
    Camera cam;
    cam.width = width;
    cam.height = height;
    cam.fx = cam.fy = focal;
    cam.cx = 0.5 * width;
    cam.cy = 0.5 * height;
    cam.world_from_camera.setIdentity();
    cam.world_from_camera.block<3, 1>(0, 0) = x;
    cam.world_from_camera.block<3, 1>(0, 1) = y;
    cam.world_from_camera.block<3, 1>(0, 2) = z;
    cam.world_from_camera.block<3, 1>(0, 3) = center;
    cameras.push_back(cam);
  }
  return cameras;
}

}  // namespace wsnerf
