#include "datasets/generator.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <utility>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/progress.h"
#include "core/scene.h"
#include "datasets/blur_synthesis.h"
#include "datasets/procedural_scene.h"
#include "datasets/random_utils.h"
#include "datasets/ray_tracer.h"
#include "datasets/realism.h"
#include "datasets/scene_io.h"

namespace wsnerf {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;
constexpr int kHold = 8;

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string ViewStem(int i) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%03d", i);
  return buf;
}

at::Tensor ToTensor(const std::vector<float>& data, int width, int height, int channels) {
  return at::from_blob(const_cast<float*>(data.data()), {height, width, channels}, at::kFloat).clone();
}

void WritePng(const std::string& path, const std::vector<float>& encoded, int width, int height) {
  Image im;
  im.data = ToTensor(encoded, width, height, 3);
  im.color_space = ColorSpace::kSrgb;  // gamma-2.2 values stored as they are (see header)
  WriteImage(path, im);
}

void WriteExr(const std::string& path, const std::vector<float>& linear, int width, int height,
              int channels) {
  Image im;
  std::vector<float> rgb = linear;
  if (channels == 1) {
    rgb.resize(linear.size() * 3);
    for (size_t i = 0; i < linear.size(); ++i) rgb[i * 3] = rgb[i * 3 + 1] = rgb[i * 3 + 2] = linear[i];
  }
  im.data = ToTensor(rgb, width, height, 3);
  im.color_space = ColorSpace::kLinear;
  WriteImage(path, im);
}

std::vector<float> Gamma(const std::vector<float>& linear) {
  std::vector<float> out = linear;
  GammaEncode(&out, 2.2);
  return out;
}

// Realism settings per split (SPEC 3.2; SB and real-like are our reading).
RealismOptions RealismFor(BlurSplit split) {
  RealismOptions o;
  switch (split) {
    case BlurSplit::kMotion:
    case BlurSplit::kDefocus:
      o.iso_min = 100; o.iso_max = 1600;
      break;
    case BlurSplit::kSb:
      o.iso_min = 800; o.iso_max = 3200;
      break;
    case BlurSplit::kReal:
      o.iso_min = 1600; o.iso_max = 6400;
      break;
  }
  return o;
}

// Focus distance: the depth seen through a random pixel of the central half of the image.
DefocusParams SampleDefocus(std::mt19937_64& rng, const ProceduralScene& scene, const Camera& cam,
                            double coc_scale) {
  using internal::UniformReal;
  double u = UniformReal(rng, 0.25, 0.75) * cam.width, v = UniformReal(rng, 0.25, 0.75) * cam.height;
  Eigen::Vector3d dc((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
  double t = 1.0;
  TraceDistance(scene, cam.Center(), cam.Rotation() * dc, &t);
  DefocusParams p;
  p.focus_distance = std::max(0.3, t / dc.norm());
  // CoC radius c (pixels) of a point at twice the focus distance: c = f*a*(1/z_f - 1/(2 z_f)).
  p.coc_pixels = UniformReal(rng, 0.008, 0.025) * cam.width * coc_scale;
  p.aperture_radius = 2.0 * p.coc_pixels * p.focus_distance / cam.fx;
  return p;
}

double Median(std::vector<float> v) {
  if (v.empty()) return 1.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace


namespace {

// What every view of one scene shares: the scene, the parameters drawn once per scene and the
// output options. Filled by SetUpScene, read by the per-view steps.
struct SceneSetup {
  std::string dir;
  BlurSplit split = BlurSplit::kMotion;
  bool real_test = false;  // real/test scenes get no sharp GT (nv/, images_test/)
  std::string sharp_check_dir;  // real/test: OUT/real/sharp/<scene>, outside the evaluated split
  GeneratorPreset preset;
  int threads = 0;
  bool write_linear_exr = false;
  ProceduralScene scene;       // with its auto exposure set
  double low_light = 1.0;      // real-like under-exposure of the capture (1 elsewhere)
  double typical_depth = 1.0;  // median probe depth: scales the motion extent to pixels
  double sb_direction = 0.0;   // SB: blur direction shared by the views (rad)
  MotionSamplerOptions motion;
  RealismOptions realism;
};

// The sub-samples of one training view's exposure; `central` is the one whose depth is kept
// (the view pose itself: central sub-frame or pinhole).
struct ViewExposure {
  std::vector<ExposureSample> samples;
  int central = 0;
};

// One rendered view: its Scene entry, its generator.json record and its depth map.
struct GeneratedView {
  View view;
  Json record;
  std::vector<float> depth;
};

void CreateSceneFolders(const std::string& dir, bool real_test, bool write_linear_exr) {
  CreateDirectories(dir + "/blur");
  if (real_test) CreateDirectories(RealSharpCheckDir(dir));
  if (!real_test) {
    CreateDirectories(dir + "/nv");
    CreateDirectories(dir + "/images_test");
  }
  if (write_linear_exr) CreateDirectories(dir + "/linear");
}

ProceduralScene MakeSceneOfSplit(BlurSplit split, uint64_t seed) {
  ProceduralSceneOptions scene_options;
  if (split == BlurSplit::kSb) scene_options.light_power = 1.6;  // more saturated highlights
  return MakeProceduralScene(seed, scene_options);
}

// A small pinhole render of `view` (at most 48 px wide): cheap enough to measure the exposure
// and the typical depth of the scene before the real renders.
RayTracerOutput RenderProbe(const ProceduralScene& scene, const Camera& view, int width, int height,
                            int threads, uint64_t seed) {
  const double probe_scale = std::min(1.0, 48.0 / width);
  Camera small = view.Scaled(probe_scale);
  small.width = std::max(8, static_cast<int>(std::lround(width * probe_scale)));
  small.height = std::max(8, static_cast<int>(std::lround(height * probe_scale)));
  RayTracerOptions probe_options;
  probe_options.threads = threads;
  probe_options.seed = seed;
  return RenderPinhole(scene, small, probe_options);
}

// Auto exposure: the scale that brings the probe's mean radiance to 0.3.
double AutoExposure(const RayTracerOutput& probe) {
  double mean = 0;
  for (float v : probe.radiance) mean += v;
  mean /= std::max<size_t>(1, probe.radiance.size());
  return std::clamp(0.3 / std::max(mean, 1e-6), 0.05, 50.0);
}

// Motion extent range of the split (SB: 2-5% of the width), times the preset's study scale.
MotionSamplerOptions MotionOptionsFor(BlurSplit split, double motion_blur_scale) {
  MotionSamplerOptions o;
  if (split == BlurSplit::kSb) {
    o.min_blur_fraction = 0.02;
    o.max_blur_fraction = 0.05;
  }
  o.min_blur_fraction *= motion_blur_scale;
  o.max_blur_fraction *= motion_blur_scale;
  return o;
}

// The scene-level draws, in the order that fixes the random streams: scene (seed 1), exposure
// from the probe of the middle view (seed 4), then low light and SB direction (stream 3).
SceneSetup SetUpScene(const std::string& dir, BlurSplit split, bool real_test, uint64_t scene_seed,
                      const GeneratorPreset& preset, const Camera& middle_view, int threads,
                      bool write_linear_exr, ProceduralScene scene) {
  using internal::HashCombine;
  using internal::UniformReal;
  SceneSetup s;
  s.dir = dir;
  s.split = split;
  s.real_test = real_test;
  if (real_test) s.sharp_check_dir = RealSharpCheckDir(dir);
  s.preset = preset;
  s.threads = threads;
  s.write_linear_exr = write_linear_exr;
  s.scene = std::move(scene);
  std::mt19937_64 scene_rng(HashCombine(scene_seed, 3));
  const RayTracerOutput probe = RenderProbe(s.scene, middle_view, preset.width, preset.height,
                                            threads, HashCombine(scene_seed, 4));
  s.scene.exposure = AutoExposure(probe);
  if (split == BlurSplit::kReal) {
    s.low_light = UniformReal(scene_rng, 0.2, 0.45);  // real-like: under-exposed capture
  }
  s.typical_depth = Median(probe.depth);
  s.sb_direction = UniformReal(scene_rng, 0, 2 * kPi);  // drawn on every split: same streams
  s.motion = MotionOptionsFor(split, preset.motion_blur_scale);
  s.realism = RealismFor(split);
  return s;
}

// Options of the sharp renders of a view (GT and test views); the blurry render derives from it.
RayTracerOptions SharpRenderOptions(const SceneSetup& s, uint64_t view_seed) {
  RayTracerOptions o;
  o.pixel_samples = s.preset.sharp_pixel_samples;
  o.shadow_samples = s.preset.shadow_samples;
  o.threads = s.threads;
  o.seed = internal::HashCombine(view_seed, 7);
  return o;
}

void ScaleRadiance(double factor, std::vector<float>* radiance) {
  if (factor == 1.0) return;
  for (float& v : *radiance) v = static_cast<float>(v * factor);
}

ViewExposure SampleMotionExposure(const SceneSetup& s, const Camera& cam, std::mt19937_64& rng,
                                  Json* record) {
  const int m = s.preset.motion_subframes;
  MotionTrajectory tr = SampleMotionTrajectory(rng, cam, s.typical_depth, -1, s.motion);
  ViewExposure e;
  e.samples = MotionSamples(cam.world_from_camera, tr, m);
  e.central = m / 2;
  (*record)["motion"] = tr.ToJson();
  (*record)["subframes"] = m;
  return e;
}

ViewExposure SampleDefocusExposure(const SceneSetup& s, const Camera& cam, std::mt19937_64& rng,
                                   Json* record) {
  DefocusParams df = SampleDefocus(rng, s.scene, cam, 1.0);
  ViewExposure e;
  e.samples = DefocusSamples(cam.world_from_camera, df, s.preset.aperture_samples);
  (*record)["defocus"] = df.ToJson();
  (*record)["aperture_samples"] = s.preset.aperture_samples;
  return e;
}

// SB: motion + defocus with the blur direction correlated across the views.
ViewExposure SampleSbExposure(const SceneSetup& s, const Camera& cam, std::mt19937_64& rng,
                              Json* record) {
  const double dir_rad =
      std::fmod(s.sb_direction + internal::Normal(rng, 0.0, 0.25) + 4 * kPi, 2 * kPi);
  MotionTrajectory tr = SampleMotionTrajectory(rng, cam, s.typical_depth, dir_rad, s.motion);
  DefocusParams df = SampleDefocus(rng, s.scene, cam, 0.6);
  int n = std::max(s.preset.motion_subframes, s.preset.aperture_samples);
  if (n % 2 == 0) ++n;  // odd, so that a central sub-frame exists
  ViewExposure e;
  e.samples = MotionDefocusSamples(cam.world_from_camera, tr, df, n);
  e.central = n / 2;
  (*record)["motion"] = tr.ToJson();
  (*record)["defocus"] = df.ToJson();
  (*record)["subframes"] = n;
  return e;
}

ViewExposure SampleViewExposure(const SceneSetup& s, const Camera& cam, std::mt19937_64& rng,
                                Json* record) {
  switch (s.split) {
    case BlurSplit::kMotion:
    case BlurSplit::kReal: return SampleMotionExposure(s, cam, rng, record);
    case BlurSplit::kDefocus: return SampleDefocusExposure(s, cam, rng, record);
    case BlurSplit::kSb: return SampleSbExposure(s, cam, rng, record);
  }
  return {};
}

// A test view: nv/NNN.png, the sharp render (none on real/test scenes, where only the depth is
// rendered, for the bounds). Returns the depth map.
std::vector<float> RenderTestView(const SceneSetup& s, const Camera& cam, const std::string& stem,
                                  const RayTracerOptions& sharp_options, View* view) {
  const int w = s.preset.width, h = s.preset.height;
  if (s.real_test) {
    RayTracerOptions depth_only = sharp_options;
    depth_only.pixel_samples = 1;
    return RenderPinhole(s.scene, cam, depth_only).depth;
  }
  RayTracerOutput sharp = RenderPinhole(s.scene, cam, sharp_options);
  WritePng(s.dir + "/nv/" + stem + ".png", Gamma(sharp.radiance), w, h);
  if (s.write_linear_exr) {
    WriteExr(s.dir + "/linear/sharp_" + stem + ".exr", sharp.radiance, w, h, 3);
  }
  view->image_path = "nv/" + stem + ".png";
  return sharp.depth;
}

// The RSBlur realism pipeline on the blurry radiance: blur/NNN.png (and the linear radiance and
// saturation mask under linear/).
void WriteDegradedView(const SceneSetup& s, const std::string& stem,
                       const std::vector<float>& radiance, std::mt19937_64& rng, View* view,
                       Json* record) {
  const int w = s.preset.width, h = s.preset.height;
  RealismRecord rr;
  std::vector<uint8_t> sat;
  std::vector<float> lq = ApplyRealism(radiance, w, h, rng, s.realism, &rr, &sat);
  (*record)["realism"] = rr.ToJson();
  WritePng(s.dir + "/blur/" + stem + ".png", lq, w, h);
  view->image_path = "blur/" + stem + ".png";
  if (s.write_linear_exr) {
    WriteExr(s.dir + "/linear/blur_" + stem + ".exr", radiance, w, h, 3);
    std::vector<float> mask(sat.size() * 3);
    for (size_t k = 0; k < sat.size(); ++k) {
      mask[k * 3] = mask[k * 3 + 1] = mask[k * 3 + 2] = sat[k];
    }
    WritePng(s.dir + "/linear/sat_" + stem + ".png", mask, w, h);
  }
}

// GT of a training view, images_test/NNN.png: the central sub-frame (motion) / pinhole render
// (defocus), i.e. the view pose itself, under the same low light as the capture. A real/test
// scene's goes to its sharp_check_dir instead, so that the evaluated split keeps no GT.
void WriteTrainingGroundTruth(const SceneSetup& s, const Camera& cam, const std::string& stem,
                              const RayTracerOptions& sharp_options, View* view) {
  const int w = s.preset.width, h = s.preset.height;
  RayTracerOutput sharp = RenderPinhole(s.scene, cam, sharp_options);
  std::vector<float> gt = sharp.radiance;
  ScaleRadiance(s.low_light, &gt);
  if (s.real_test) {
    WritePng(s.sharp_check_dir + "/" + stem + ".png", Gamma(gt), w, h);
    return;
  }
  WritePng(s.dir + "/images_test/" + stem + ".png", Gamma(gt), w, h);
  if (s.write_linear_exr) WriteExr(s.dir + "/linear/sharp_" + stem + ".exr", gt, w, h, 3);
  view->sharp_path = "images_test/" + stem + ".png";
}

// A training view: blurry exposure, degraded; and its sharp GT unless real/test. Returns the
// depth map of the central sub-sample.
std::vector<float> RenderTrainingView(const SceneSetup& s, const Camera& cam,
                                      const std::string& stem,
                                      const RayTracerOptions& sharp_options, std::mt19937_64& rng,
                                      View* view, Json* record) {
  const ViewExposure exposure = SampleViewExposure(s, cam, rng, record);
  RayTracerOptions blur_options = sharp_options;
  blur_options.pixel_samples = s.preset.pixel_samples;
  blur_options.depth_sample = exposure.central;
  RayTracerOutput blur = RenderAverage(s.scene, cam, exposure.samples, blur_options);
  ScaleRadiance(s.low_light, &blur.radiance);
  WriteDegradedView(s, stem, blur.radiance, rng, view, record);
  WriteTrainingGroundTruth(s, cam, stem, sharp_options, view);
  return blur.depth;
}

// View `index` of the rig: its images, linear depth, Scene entry and generator.json record.
GeneratedView GenerateOneView(const SceneSetup& s, const Camera& cam, int index,
                              uint64_t scene_seed) {
  const std::string stem = ViewStem(index);
  const bool test_view = IsHoldTestIndex(index, kHold);
  const uint64_t view_seed = internal::HashCombine(scene_seed, 100 + static_cast<uint64_t>(index));
  std::mt19937_64 view_rng(view_seed);
  GeneratedView out;
  out.record = Json{{"index", index}, {"name", stem}, {"role", test_view ? "test" : "train"}};
  out.view.name = stem;
  out.view.camera = cam;
  const RayTracerOptions sharp_options = SharpRenderOptions(s, view_seed);
  if (test_view) {
    out.depth = RenderTestView(s, cam, stem, sharp_options, &out.view);
  } else {
    out.depth = RenderTrainingView(s, cam, stem, sharp_options, view_rng, &out.view, &out.record);
  }
  if (s.write_linear_exr && !out.depth.empty()) {
    const int w = s.preset.width, h = s.preset.height;
    WriteExr(s.dir + "/linear/depth_" + stem + ".exr", out.depth, w, h, 1);
  }
  out.view.role = test_view ? ViewRole::kTest : ViewRole::kTrain;
  return out;
}

Scene EmptySceneRecord(const std::string& dir) {
  Scene scene;
  scene.root = dir;
  scene.name = fs::path(dir).filename().string();
  scene.hold = kHold;
  scene.color_space = ColorSpace::kSrgb;
  return scene;
}

// near/far: 10% margins around the depth range of all views.
void SetSceneBounds(const std::vector<float>& min_depth, const std::vector<float>& max_depth,
                    Scene* scene) {
  scene->near = 0.9 * *std::min_element(min_depth.begin(), min_depth.end());
  scene->far = 1.1 * *std::max_element(max_depth.begin(), max_depth.end());
}

// The scene's generator.json: every sampled parameter, no timings (byte-identical per seed).
Json SceneRecordJson(const SceneSetup& s, bool is_test_scene, uint64_t scene_seed, int num_views,
                     const Scene& out_scene, const Json& views) {
  const GeneratorPreset& preset = s.preset;
  Json j;
  j["split"] = BlurSplitName(s.split);
  j["role"] = is_test_scene ? "test" : "train";
  j["scene_seed"] = scene_seed;
  j["preset"] = {{"name", preset.name},
                 {"width", preset.width},
                 {"height", preset.height},
                 {"motion_subframes", preset.motion_subframes},
                 {"aperture_samples", preset.aperture_samples},
                 {"motion_blur_scale", preset.motion_blur_scale},
                 {"pixel_samples", preset.pixel_samples},
                 {"sharp_pixel_samples", preset.sharp_pixel_samples},
                 {"shadow_samples", preset.shadow_samples}};
  j["num_views"] = num_views;
  j["hold"] = kHold;
  j["near"] = out_scene.near;
  j["far"] = out_scene.far;
  j["low_light_factor"] = s.low_light;
  j["typical_depth"] = s.typical_depth;
  if (s.split == BlurSplit::kSb) j["sb_direction_rad"] = s.sb_direction;
  j["realism_options"] = {{"iso_min", s.realism.iso_min}, {"iso_max", s.realism.iso_max},
                          {"alpha_min", s.realism.alpha_min}, {"alpha_max", s.realism.alpha_max},
                          {"gamma", s.realism.gamma}, {"demosaic", "malvar2004"}};
  j["test_gt"] = !s.real_test;
  j["scene"] = ProceduralSceneJson(s.scene);
  j["views"] = views;
  return j;
}

}  // namespace

Json GenerateOneScene(const std::string& dir, BlurSplit split, bool is_test_scene,
                      uint64_t scene_seed, const GeneratorPreset& preset, int num_views,
                      int threads, bool write_linear_exr) {
  preset.Check();
  using internal::HashCombine;
  const bool real_test = split == BlurSplit::kReal && is_test_scene;
  CreateSceneFolders(dir, real_test, write_linear_exr);
  ProceduralScene scene = MakeSceneOfSplit(split, HashCombine(scene_seed, 1));
  const std::vector<Camera> cameras = MakeForwardFacingRig(scene, HashCombine(scene_seed, 2),
                                                           preset.width, preset.height, num_views);
  const SceneSetup setup =
      SetUpScene(dir, split, real_test, scene_seed, preset, cameras[num_views / 2], threads,
                 write_linear_exr, std::move(scene));

  Scene out_scene = EmptySceneRecord(dir);
  Json views = Json::array();
  std::vector<float> min_depth, max_depth;
  for (int i = 0; i < num_views; ++i) {
    GeneratedView v = GenerateOneView(setup, cameras[i], i, scene_seed);
    if (!v.depth.empty()) {
      min_depth.push_back(*std::min_element(v.depth.begin(), v.depth.end()));
      max_depth.push_back(*std::max_element(v.depth.begin(), v.depth.end()));
    }
    out_scene.views.push_back(std::move(v.view));
    views.push_back(std::move(v.record));
  }
  SetSceneBounds(min_depth, max_depth, &out_scene);
  WriteScenePoseFiles(dir, out_scene, SceneWriteOptions());

  Json j = SceneRecordJson(setup, is_test_scene, scene_seed, num_views, out_scene, views);
  WriteJsonFile(dir + "/generator.json", j);
  return j;
}

namespace {

cv::Mat LoadPanel(const std::string& path, int panel_w, int panel_h) {
  cv::Mat panel(panel_h, panel_w, CV_32FC3, cv::Scalar(0.35, 0.35, 0.35));
  if (path.empty() || !fs::exists(path)) {
    cv::putText(panel, "no GT", cv::Point(6, panel_h / 2), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                cv::Scalar(0.9, 0.9, 0.9), 1, cv::LINE_AA);
    return panel;
  }
  Image im = ReadImage(path);
  at::Tensor t = im.data.contiguous();
  cv::Mat src(static_cast<int>(im.Height()), static_cast<int>(im.Width()), CV_32FC3, t.data_ptr<float>());
  cv::resize(src, panel, cv::Size(panel_w, panel_h), 0, 0, cv::INTER_AREA);
  return panel;
}

void WritePreview(const std::string& path, const std::vector<GeneratedScene>& scenes,
                  const std::vector<BlurSplit>& splits, const GeneratorPreset& preset) {
  const int panel_h = std::min(preset.height, 128);
  const int panel_w = static_cast<int>(std::lround(panel_h * preset.width / double(preset.height)));
  const int pairs = 2, gap = 4;
  const int width = pairs * 2 * panel_w + (pairs * 2 + 1) * gap;
  const int height = static_cast<int>(splits.size()) * (panel_h + gap) + gap;
  cv::Mat canvas(height, width, CV_32FC3, cv::Scalar(1, 1, 1));
  int row = 0;
  for (BlurSplit split : splits) {
    const GeneratedScene* chosen = nullptr;
    for (const GeneratedScene& s : scenes) {
      if (s.split == split && (chosen == nullptr || (chosen->role == "test" && s.role == "train" &&
                                                      split == BlurSplit::kReal))) {
        chosen = &s;
      }
    }
    if (chosen == nullptr) continue;
    const int y = gap + row * (panel_h + gap);
    for (int p = 0; p < pairs; ++p) {
      const std::string stem = ViewStem(1 + p * 4);  // training views 001 and 005
      cv::Mat blur = LoadPanel(chosen->dir + "/blur/" + stem + ".png", panel_w, panel_h);
      cv::Mat sharp = LoadPanel(chosen->dir + "/images_test/" + stem + ".png", panel_w, panel_h);
      const int x = gap + p * 2 * (panel_w + gap);
      blur.copyTo(canvas(cv::Rect(x, y, panel_w, panel_h)));
      sharp.copyTo(canvas(cv::Rect(x + panel_w + gap, y, panel_w, panel_h)));
    }
    std::string label = BlurSplitName(split) + " (blurry | sharp)";
    cv::putText(canvas, label, cv::Point(gap + 3, y + 13), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
    cv::putText(canvas, label, cv::Point(gap + 3, y + 13), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(1, 1, 1), 1, cv::LINE_AA);
    ++row;
  }
  Image im;
  im.data = at::from_blob(canvas.ptr<float>(), {height, width, 3}, at::kFloat).clone().clamp(0, 1);
  im.color_space = ColorSpace::kSrgb;
  WriteImage(path, im);
}

}  // namespace

GeneratorResult Generate(const GeneratorOptions& options) {
  options.Check();
  const GeneratorPreset preset = options.ResolvedPreset();
  const auto t0 = Clock::now();
  CreateDirectories(options.out_dir);
  struct Job {
    BlurSplit split;
    bool test;
    int index;
  };
  std::vector<Job> jobs;
  for (BlurSplit split : options.splits) {
    for (int i = 0; i < preset.test_scenes; ++i) jobs.push_back({split, true, i});
    // Real-like has no training scenes: its 2D networks are the motion ones (as DeepDeblurRF
    // applies its motion weights to real data).
    if (split == BlurSplit::kReal) continue;
    for (int i = 0; i < preset.train_scenes; ++i) jobs.push_back({split, false, i});
  }
  GeneratorResult result;
  Progress progress("generate", static_cast<int64_t>(jobs.size()), "scenes",
                    options.progress ? stdout : nullptr);
  progress.min_interval_s = 0.0;
  Json scenes = Json::array();
  int done = 0;
  for (const Job& job : jobs) {
    const auto ts = Clock::now();
    char name[32];
    std::snprintf(name, sizeof(name), "scene%03d", job.index);
    GeneratedScene g;
    g.split = job.split;
    g.role = job.test ? "test" : "train";
    g.name = name;
    g.dir = (fs::path(options.out_dir) / BlurSplitName(job.split) / g.role / g.name).string();
    const uint64_t split_index = static_cast<uint64_t>(job.split);
    const uint64_t scene_seed = internal::HashCombine(
        options.seed, split_index + 1, (job.test ? 0 : 100000) + static_cast<uint64_t>(job.index));
    GenerateOneScene(g.dir, job.split, job.test, scene_seed, preset.ForSplit(job.split),
                     options.num_views, options.threads,
                     options.write_linear_exr);
    g.seconds = Seconds(ts);
    result.scenes.push_back(g);
    scenes.push_back({{"split", BlurSplitName(g.split)}, {"role", g.role}, {"name", g.name},
                      {"dir", fs::path(g.dir).lexically_relative(options.out_dir).string()},
                      {"scene_seed", scene_seed}, {"seconds", g.seconds}});
    ++done;
    if (options.progress) progress.Update(done, BlurSplitName(g.split) + "/" + g.role + "/" + g.name);
  }
  if (options.progress) progress.Finish();
  if (options.write_preview) {
    result.preview_path = (fs::path(options.out_dir) / "preview.png").string();
    WritePreview(result.preview_path, result.scenes, options.splits, preset);
  }
  result.seconds = Seconds(t0);
  Json splits = Json::array();
  for (BlurSplit s : options.splits) splits.push_back(BlurSplitName(s));
  Json j;
  j["seed"] = options.seed;
  j["preset"] = {{"name", preset.name},
                 {"width", preset.width},
                 {"height", preset.height},
                 {"test_scenes", preset.test_scenes},
                 {"train_scenes", preset.train_scenes},
                 {"motion_subframes", preset.motion_subframes},
                 {"aperture_samples", preset.aperture_samples},
                 {"motion_blur_scale", preset.motion_blur_scale},
                 {"pixel_samples", preset.pixel_samples},
                 {"sharp_pixel_samples", preset.sharp_pixel_samples},
                 {"shadow_samples", preset.shadow_samples},
                 {"real_scale", preset.real_scale}};
  j["splits"] = splits;
  j["num_views"] = options.num_views;
  j["hold"] = kHold;
  j["threads"] = options.threads;
  j["scenes"] = scenes;
  j["seconds"] = result.seconds;
  j["layout"] = "OUT/<split>/<test|train>/<scene>/{blur,nv,images_test,hold=8,poses_bounds.npy,transforms.json,generator.json}";
  WriteJsonFile((fs::path(options.out_dir) / "generator.json").string(), j);
  return result;
}

}  // namespace wsnerf
