#include "datasets/ray_tracer.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <mutex>
#include <thread>

#include "core/error.h"
#include "datasets/random_utils.h"

namespace wsnerf {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kEps = 1e-6;
constexpr double kGoldenAngle = 2.399963229728653;

struct Hit {
  double t = 1e30;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  double u = 0, v = 0;
  const Material* material = nullptr;
  const Light* light = nullptr;  // hit an emitter
};

// Entry/exit distances of a ray with a sphere; false on a miss.
bool SphereInterval(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& c,
                    double r, double* t0, double* t1) {
  Eigen::Vector3d oc = o - c;
  double b = oc.dot(d);
  double cc = oc.squaredNorm() - r * r;
  double disc = b * b - cc;
  if (disc < 0) return false;
  double s = std::sqrt(disc);
  *t0 = -b - s;
  *t1 = -b + s;
  return *t1 > kEps;
}

// Triplanar pattern coordinates from a local point and normal.
void Triplanar(const Eigen::Vector3d& q, const Eigen::Vector3d& n, double* u, double* v) {
  Eigen::Vector3d a = n.cwiseAbs();
  if (a.x() >= a.y() && a.x() >= a.z()) {
    *u = q.z(); *v = q.y();
  } else if (a.y() >= a.z()) {
    *u = q.x(); *v = q.z();
  } else {
    *u = q.x(); *v = q.y();
  }
}

double TorusSdf(const Eigen::Vector3d& p, double big_r, double small_r) {
  double k = std::hypot(p.x(), p.z()) - big_r;
  return std::hypot(k, p.y()) - small_r;
}

// Which surface of a cylinder a ray hit (its normal and pattern coordinates differ).
enum class CylinderPart { kSide, kBottomCap, kTopCap };

// Normal and pattern coordinates of a hit, in the shape's local frame.
struct LocalShading {
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  double u = 0, v = 0;
};

// Sphere: the bounding sphere [b0, b1] is the sphere itself.
bool SphereDistance(double b0, double b1, double* t) {
  *t = b0 > kEps ? b0 : b1;
  return *t > kEps;
}

LocalShading SphereShading(const Eigen::Vector3d& q) {
  LocalShading s;
  s.normal = q.normalized();
  Triplanar(q, s.normal, &s.u, &s.v);
  return s;
}

// Box of half extents `half` centred at the origin: slab test.
bool BoxDistance(const Eigen::Vector3d& half, const Eigen::Vector3d& ol, const Eigen::Vector3d& dl,
                 double* t) {
  double tmin = -1e30, tmax = 1e30;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(dl[i]) < 1e-12) {
      if (std::abs(ol[i]) > half[i]) return false;
      continue;
    }
    double ta = (-half[i] - ol[i]) / dl[i], tb = (half[i] - ol[i]) / dl[i];
    if (ta > tb) std::swap(ta, tb);
    tmin = std::max(tmin, ta);
    tmax = std::min(tmax, tb);
  }
  if (tmax < tmin || tmax <= kEps) return false;
  *t = tmin > kEps ? tmin : tmax;
  return true;
}

// The face normal is the axis along which the hit point is relatively farthest out.
LocalShading BoxShading(const Eigen::Vector3d& half, const Eigen::Vector3d& q) {
  int axis = 0;
  double best = -1;
  for (int i = 0; i < 3; ++i) {
    double f = std::abs(q[i]) / half[i];
    if (f > best) {
      best = f;
      axis = i;
    }
  }
  LocalShading s;
  s.normal[axis] = q[axis] > 0 ? 1 : -1;
  Triplanar(q, s.normal, &s.u, &s.v);
  return s;
}

// Cylinder along local y, radius `rad`, y in [-hh, hh]: the side, then the two caps.
bool CylinderDistance(double rad, double hh, const Eigen::Vector3d& ol, const Eigen::Vector3d& dl,
                      double* t, CylinderPart* part) {
  double best = 1e30;
  bool found = false;
  double a = dl.x() * dl.x() + dl.z() * dl.z();
  if (a > 1e-14) {
    double b = ol.x() * dl.x() + ol.z() * dl.z();
    double c = ol.x() * ol.x() + ol.z() * ol.z() - rad * rad;
    double disc = b * b - a * c;
    if (disc >= 0) {
      double sq = std::sqrt(disc);
      for (double tc : {(-b - sq) / a, (-b + sq) / a}) {
        if (tc > kEps && tc < best && std::abs(ol.y() + tc * dl.y()) <= hh) {
          best = tc;
          *part = CylinderPart::kSide;
          found = true;
          break;
        }
      }
    }
  }
  if (std::abs(dl.y()) > 1e-14) {
    for (double cap : {-hh, hh}) {
      double tc = (cap - ol.y()) / dl.y();
      if (tc > kEps && tc < best) {
        double x = ol.x() + tc * dl.x(), z = ol.z() + tc * dl.z();
        if (x * x + z * z <= rad * rad) {
          best = tc;
          *part = cap > 0 ? CylinderPart::kTopCap : CylinderPart::kBottomCap;
          found = true;
        }
      }
    }
  }
  *t = best;
  return found;
}

// Side: the pattern wraps around (u = arc length); caps: planar.
LocalShading CylinderShading(double rad, CylinderPart part, const Eigen::Vector3d& q) {
  LocalShading s;
  if (part == CylinderPart::kSide) {
    s.normal = Eigen::Vector3d(q.x(), 0, q.z()).normalized();
    s.u = std::atan2(q.z(), q.x()) * rad;
    s.v = q.y();
  } else {
    s.normal = Eigen::Vector3d(0, part == CylinderPart::kTopCap ? 1 : -1, 0);
    s.u = q.x();
    s.v = q.z();
  }
  return s;
}

// Torus around local y: sphere tracing of its SDF inside the bounding interval [b0, b1].
bool TorusDistance(double big_r, double small_r, double b0, double b1, const Eigen::Vector3d& ol,
                   const Eigen::Vector3d& dl, double* t) {
  double tc = std::max(b0, kEps);
  for (int step = 0; step < 160 && tc < b1; ++step) {
    double dist = TorusSdf(ol + tc * dl, big_r, small_r);
    if (dist < 1e-5) {
      *t = tc;
      return true;
    }
    tc += dist;
  }
  return false;
}

LocalShading TorusShading(double big_r, double small_r, const Eigen::Vector3d& q) {
  LocalShading s;
  double k = std::hypot(q.x(), q.z());
  double f = k > 1e-12 ? 1.0 - big_r / k : 0.0;
  s.normal = Eigen::Vector3d(q.x() * f, q.y(), q.z() * f).normalized();
  s.u = std::atan2(q.z(), q.x()) * big_r;
  s.v = std::atan2(q.y(), k - big_r) * small_r * 2.0;
  return s;
}

// First hit distance of the local ray (ol, dl) with shape s; [b0, b1] is its bounding-sphere
// interval. `part` is set for cylinders.
bool LocalDistance(const Shape& s, const Eigen::Vector3d& ol, const Eigen::Vector3d& dl, double b0,
                   double b1, double* t, CylinderPart* part) {
  switch (s.type) {
    case ShapeType::kSphere: return SphereDistance(b0, b1, t);
    case ShapeType::kBox: return BoxDistance(s.size, ol, dl, t);
    case ShapeType::kCylinder: return CylinderDistance(s.size.x(), s.size.y(), ol, dl, t, part);
    case ShapeType::kTorus: return TorusDistance(s.size.x(), s.size.y(), b0, b1, ol, dl, t);
  }
  return false;
}

LocalShading ShadeLocal(const Shape& s, CylinderPart part, const Eigen::Vector3d& q) {
  switch (s.type) {
    case ShapeType::kSphere: return SphereShading(q);
    case ShapeType::kBox: return BoxShading(s.size, q);
    case ShapeType::kCylinder: return CylinderShading(s.size.x(), part, q);
    case ShapeType::kTorus: return TorusShading(s.size.x(), s.size.y(), q);
  }
  return {};
}

// Intersects one shape; on a hit closer than hit->t fills hit (normal, pattern coords). The
// bounding sphere rejects most rays before the ray is moved into the shape's local frame.
bool IntersectShape(const Shape& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                    double t_max, Hit* hit, bool need_shading) {
  double b0, b1;
  if (!SphereInterval(o, d, s.center, s.bound_radius, &b0, &b1)) return false;
  if (b0 > t_max) return false;
  const Eigen::Matrix3d& r = s.world_from_local;
  Eigen::Vector3d ol = r.transpose() * (o - s.center);
  Eigen::Vector3d dl = r.transpose() * d;
  double t = -1;
  CylinderPart part = CylinderPart::kSide;
  if (!LocalDistance(s, ol, dl, b0, b1, &t, &part)) return false;
  if (t >= hit->t || t > t_max) return false;
  hit->t = t;
  if (need_shading) {
    const LocalShading local = ShadeLocal(s, part, ol + t * dl);
    hit->normal = (r * local.normal).normalized();
    hit->u = local.u;
    hit->v = local.v;
    hit->material = &s.material;
    hit->light = nullptr;
  }
  return true;
}

bool Intersect(const ProceduralScene& scene, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
               bool see_lights, Hit* hit) {
  bool any = false;
  for (const RoomPlane& p : scene.planes) {
    double dd = d[p.axis];
    if (std::abs(dd) < 1e-14) continue;
    double t = (p.offset - o[p.axis]) / dd;
    if (t > kEps && t < hit->t) {
      hit->t = t;
      hit->normal = p.normal;
      Eigen::Vector3d q = o + t * d;
      int a0 = (p.axis + 1) % 3, a1 = (p.axis + 2) % 3;
      hit->u = q[a0];
      hit->v = q[a1];
      hit->material = &p.material;
      hit->light = nullptr;
      any = true;
    }
  }
  for (const Shape& s : scene.shapes) any |= IntersectShape(s, o, d, hit->t, hit, true);
  if (see_lights) {
    for (const Light& l : scene.lights) {
      double t0, t1;
      if (SphereInterval(o, d, l.position, l.radius, &t0, &t1) && t0 > kEps && t0 < hit->t) {
        hit->t = t0;
        hit->light = &l;
        hit->material = nullptr;
        any = true;
      }
    }
  }
  return any;
}

bool Occluded(const ProceduralScene& scene, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
              double dist) {
  Hit hit;
  hit.t = dist;
  for (const Shape& s : scene.shapes) {
    if (IntersectShape(s, o, d, dist, &hit, false)) return true;
  }
  return false;
}

Eigen::Vector3d Shade(const ProceduralScene& scene, const Eigen::Vector3d& o,
                      const Eigen::Vector3d& d, int shadow_samples, internal::PixelRng& rng,
                      double* depth_t) {
  Hit hit;
  if (!Intersect(scene, o, d, true, &hit)) {
    if (depth_t) *depth_t = 1e3;
    return Eigen::Vector3d::Zero();
  }
  if (depth_t) *depth_t = hit.t;
  if (hit.light != nullptr) return hit.light->emitted_radiance * scene.exposure;
  Eigen::Vector3d n = hit.normal;
  if (n.dot(d) > 0) n = -n;
  Eigen::Vector3d p = o + hit.t * d + n * 1e-5;
  Eigen::Vector3d albedo = EvalTexture(*hit.material, hit.u, hit.v);
  Eigen::Vector3d irradiance = scene.ambient;
  Eigen::Vector3d specular = Eigen::Vector3d::Zero();
  for (const Light& light : scene.lights) {
    Eigen::Vector3d to_light = light.position - p;
    double center_dist = to_light.norm();
    Eigen::Vector3d w = to_light / center_dist;
    // Orthonormal basis of the disc facing p.
    Eigen::Vector3d a = std::abs(w.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    Eigen::Vector3d e1 = w.cross(a).normalized(), e2 = w.cross(e1);
    double phase = rng.Uniform() * 2 * kPi;
    double jitter = rng.Uniform();
    Eigen::Vector3d e_sum = Eigen::Vector3d::Zero(), s_sum = Eigen::Vector3d::Zero();
    for (int k = 0; k < shadow_samples; ++k) {
      double rr = light.radius * std::sqrt((k + jitter) / shadow_samples);
      double th = phase + k * kGoldenAngle;
      Eigen::Vector3d q = light.position + rr * (std::cos(th) * e1 + std::sin(th) * e2);
      Eigen::Vector3d l = q - p;
      double dist2 = l.squaredNorm();
      double dist = std::sqrt(dist2);
      l /= dist;
      double ndl = n.dot(l);
      if (ndl <= 0) continue;
      if (Occluded(scene, p, l, dist)) continue;
      Eigen::Vector3d e = light.intensity * (ndl / dist2);
      e_sum += e;
      Eigen::Vector3d h = (l - d).normalized();
      s_sum += e * std::pow(std::max(0.0, n.dot(h)), hit.material->shininess);
    }
    irradiance += e_sum / shadow_samples;
    specular += s_sum * (hit.material->specular / shadow_samples);
  }
  return (albedo.cwiseProduct(irradiance) + specular) * scene.exposure;
}

}  // namespace

void RayTracerOptions::Check() const {
  WSNERF_USER_CHECK(pixel_samples >= 1 && pixel_samples <= 1024, "render: pixel_samples ",
                    pixel_samples, " must be in [1, 1024]");
  WSNERF_USER_CHECK(shadow_samples >= 1 && shadow_samples <= 256, "render: shadow_samples ",
                    shadow_samples, " must be in [1, 256]");
  WSNERF_USER_CHECK(threads >= 0, "render: threads must be >= 0");
}

void ParallelForRows(int count, int threads, const std::function<void(int)>& fn) {
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = std::min(threads, std::max(count, 1));
  if (threads == 1) {
    for (int i = 0; i < count; ++i) fn(i);
    return;
  }
  std::atomic<int> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&] {
      for (int i = next++; i < count; i = next++) {
        try {
          fn(i);
        } catch (...) {
          std::lock_guard<std::mutex> lock(error_mutex);
          if (!error) error = std::current_exception();
        }
      }
    });
  }
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);
}

bool TraceDistance(const ProceduralScene& scene, const Eigen::Vector3d& origin,
                   const Eigen::Vector3d& direction, double* t) {
  Hit hit;
  bool any = Intersect(scene, origin, direction.normalized(), false, &hit);
  *t = hit.t;
  return any;
}

RayTracerOutput RenderAverage(const ProceduralScene& scene, const Camera& camera,
                           const std::vector<ExposureSample>& samples, const RayTracerOptions& options) {
  options.Check();
  WSNERF_USER_CHECK(!samples.empty(), "render: no sub-samples");
  WSNERF_USER_CHECK(camera.width > 0 && camera.height > 0, "render: empty image size");
  const int w = camera.width, h = camera.height;
  RayTracerOutput out;
  out.width = w;
  out.height = h;
  out.radiance.assign(static_cast<size_t>(w) * h * 3, 0.0f);
  const bool want_depth = options.depth_sample >= 0 &&
                          options.depth_sample < static_cast<int>(samples.size());
  if (want_depth) out.depth.assign(static_cast<size_t>(w) * h, 0.0f);
  const int ps = options.pixel_samples;
  const int grid = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(ps))));
  const double inv = 1.0 / (static_cast<double>(samples.size()) * ps);

  ParallelForRows(h, options.threads, [&](int y) {
    for (int x = 0; x < w; ++x) {
      const uint64_t pixel_seed =
          internal::HashCombine(options.seed, static_cast<uint64_t>(y) * w + x, 0x5EEDULL);
      double lens_angle = 0;
      if (options.rotate_lens_per_pixel) {
        internal::PixelRng lr(pixel_seed ^ 0xA5A5A5A5ULL);
        lens_angle = lr.Uniform() * 2 * kPi;
      }
      const double ca = std::cos(lens_angle), sa = std::sin(lens_angle);
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (size_t k = 0; k < samples.size(); ++k) {
        const ExposureSample& s = samples[k];
        internal::PixelRng rng(pixel_seed);  // same stream for every sub-sample (see header)
        const Eigen::Matrix3d rot = s.world_from_camera.block<3, 3>(0, 0);
        const Eigen::Vector3d center = s.world_from_camera.block<3, 1>(0, 3);
        const Eigen::Vector2d lens(ca * s.lens.x() - sa * s.lens.y(), sa * s.lens.x() + ca * s.lens.y());
        const bool thin_lens = lens.squaredNorm() > 0;
        for (int j = 0; j < ps; ++j) {
          double jx = 0.5, jy = 0.5;
          if (ps > 1) {
            jx = ((j % grid) + rng.Uniform()) / grid;
            jy = ((j / grid) + rng.Uniform()) / grid;
          }
          Eigen::Vector3d dc((x + jx - camera.cx) / camera.fx, (y + jy - camera.cy) / camera.fy, 1.0);
          Eigen::Vector3d oc = Eigen::Vector3d::Zero();
          if (thin_lens) {
            Eigen::Vector3d focus = dc * s.focus_distance;
            oc = Eigen::Vector3d(lens.x(), lens.y(), 0.0);
            dc = focus - oc;
          }
          Eigen::Vector3d o = center + rot * oc;
          Eigen::Vector3d d = (rot * dc).normalized();
          sum += Shade(scene, o, d, options.shadow_samples, rng, nullptr);
        }
        if (want_depth && static_cast<int>(k) == options.depth_sample) {
          Eigen::Vector3d dc((x + 0.5 - camera.cx) / camera.fx, (y + 0.5 - camera.cy) / camera.fy, 1.0);
          double t;
          TraceDistance(scene, center, rot * dc, &t);
          out.depth[static_cast<size_t>(y) * w + x] = static_cast<float>(t / dc.norm());
        }
      }
      float* px = &out.radiance[(static_cast<size_t>(y) * w + x) * 3];
      for (int c = 0; c < 3; ++c) px[c] = static_cast<float>(sum[c] * inv);
    }
  });
  return out;
}

RayTracerOutput RenderPinhole(const ProceduralScene& scene, const Camera& camera,
                           const RayTracerOptions& options) {
  ExposureSample s;
  s.world_from_camera = camera.world_from_camera;
  return RenderAverage(scene, camera, {s}, options);
}

}  // namespace wsnerf
