#include "engine/trainer/trainer_test_scene.h"

#include <cmath>
#include <filesystem>
#include <random>

#include "core/atomic_file.h"
#include "core/image_io.h"
#include "core/testing.h"

namespace wsnerf::testing {
namespace {

Eigen::Vector3d Texture(double x, double y) {
  const double checker = (static_cast<int>(std::floor(3 * x) + std::floor(3 * y)) & 1) ? 0.75 : 0.15;
  return Eigen::Vector3d(0.5 + 0.35 * std::sin(5 * x) * std::cos(4 * y), checker,
                         0.5 + 0.35 * std::sin(7 * x + 3 * y));
}

// Linear radiance image of the plane seen from world_from_camera.
at::Tensor RenderPlane(const Camera& c, const Eigen::Matrix4d& pose, double depth) {
  at::Tensor image = at::empty({c.height, c.width, 3}, at::kFloat);
  float* out = image.data_ptr<float>();
  const Eigen::Matrix3d r = pose.block<3, 3>(0, 0);
  const Eigen::Vector3d o = pose.block<3, 1>(0, 3);
  for (int y = 0; y < c.height; ++y) {
    for (int x = 0; x < c.width; ++x) {
      Eigen::Vector3d d = r * Eigen::Vector3d((x + 0.5 - c.cx) / c.fx, (y + 0.5 - c.cy) / c.fy, 1);
      const double t = (depth - o.z()) / d.z();
      Eigen::Vector3d p = o + t * d;
      Eigen::Vector3d color = Texture(p.x(), p.y());
      for (int ch = 0; ch < 3; ++ch) out[(y * c.width + x) * 3 + ch] = static_cast<float>(color[ch]);
    }
  }
  return image;
}

void Save(const std::string& path, const at::Tensor& linear) {
  Image image;
  image.data = linear;
  image.color_space = ColorSpace::kLinear;
  WriteImage(path, image);
}

}  // namespace

Scene MakePlaneScene(const std::string& dir, const PlaneSceneOptions& options) {
  CreateDirectories(dir + "/images");
  CreateDirectories(dir + "/images_test");
  Scene scene;
  scene.root = dir;
  scene.name = std::filesystem::path(dir).filename().string();
  scene.near = options.plane_depth * 0.5;
  scene.far = options.plane_depth * 1.6;
  scene.hold = options.hold;
  std::mt19937 rng(options.seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const int side = static_cast<int>(std::ceil(std::sqrt(options.num_views)));
  for (int i = 0; i < options.num_views; ++i) {
    View view;
    char name[16];
    std::snprintf(name, sizeof(name), "%03d", i);
    view.name = name;
    Camera& c = view.camera;
    c.width = options.width;
    c.height = options.height;
    c.fx = c.fy = 0.9 * options.width;
    c.cx = options.width / 2.0;
    c.cy = options.height / 2.0;
    c.world_from_camera.block<3, 1>(0, 3) =
        Eigen::Vector3d(0.15 * (i % side - 1), 0.1 * (i / side - 1), 0.0);
    const bool test = IsHoldTestIndex(i, options.hold);
    at::Tensor sharp = RenderPlane(c, c.world_from_camera, options.plane_depth);
    view.image_path = "images/" + view.name + ".png";
    if (test || (options.blur_angle == 0 && options.blur_shift == 0)) {
      Save(dir + "/" + view.image_path, sharp);
    } else {
      // Exposure centred on the pose: sub-frame k at s in [-0.5, 0.5].
      Eigen::Vector3d axis(uniform(rng), uniform(rng), 0.3 * uniform(rng));
      axis.normalize();
      Eigen::Vector3d shift(uniform(rng), uniform(rng), 0.0);
      at::Tensor sum = at::zeros_like(sharp);
      for (int k = 0; k < options.subframes; ++k) {
        const double s = options.subframes == 1 ? 0.0 : k / (options.subframes - 1.0) - 0.5;
        Eigen::Matrix4d offset = Eigen::Matrix4d::Identity();
        offset.block<3, 3>(0, 0) = Eigen::AngleAxisd(s * options.blur_angle, axis).toRotationMatrix();
        offset.block<3, 1>(0, 3) = s * options.blur_shift * shift;
        sum += RenderPlane(c, c.world_from_camera * offset, options.plane_depth);
      }
      Save(dir + "/" + view.image_path, sum / options.subframes);
    }
    if (!test) {
      view.sharp_path = "images_test/" + view.name + ".png";
      Save(dir + "/" + view.sharp_path, sharp);
    }
    scene.views.push_back(view);
  }
  ApplyHoldSplit(&scene, options.hold);
  return scene;
}

TrainerOptions SmallTrainerOptions() {
  TrainerOptions o;
  o.iterations = 8;
  o.sampler.patch_size = 8;
  o.sampler.num_patches = 4;
  o.field.encoding.num_levels = 6;
  o.field.encoding.log2_table_size = 12;
  o.field.encoding.max_resolution = 128;
  o.field.density_hidden_width = 32;
  o.field.color_hidden_width = 32;
  o.render.max_samples_per_ray = 24;
  o.render.stratified = true;
  o.occupancy.resolution = 16;
  o.occupancy.update_every = 4;
  o.occupancy.warmup_steps = 8;
  o.probe_every = 0;
  o.checkpoint_every = 4;
  o.log_every = 2;
  o.progress_interval_s = 1e9;
  return o;
}

TrainerOptions SmallGuidedTrainerOptions(int iterations) {
  TrainerOptions o;
  o.iterations = iterations;
  o.sampler.patch_size = 16;
  o.sampler.num_patches = 2;
  o.field.encoding.num_levels = 6;
  o.field.encoding.log2_table_size = 12;
  o.field.encoding.max_resolution = 128;
  o.field.density_hidden_width = 32;
  o.field.color_hidden_width = 32;
  o.render.max_samples_per_ray = 16;
  o.occupancy.resolution = 16;
  o.probe_every = 0;
  o.checkpoint_every = 5;
  o.log_every = 5;
  o.progress_interval_s = 1e9;
  return o;
}

Scene MakeSmallBlurryScene(const std::string& name) {
  PlaneSceneOptions options;
  options.width = 32;
  options.height = 24;
  options.blur_angle = 0.05;
  return MakePlaneScene(MakeTempDir(name), options);
}

}  // namespace wsnerf::testing
