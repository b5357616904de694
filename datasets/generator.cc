#include "datasets/generator.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>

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

std::string BlurSplitName(BlurSplit split) {
  switch (split) {
    case BlurSplit::kMotion: return "motion";
    case BlurSplit::kDefocus: return "defocus";
    case BlurSplit::kSb: return "sb";
    case BlurSplit::kReal: return "real";
  }
  return "?";
}

BlurSplit ParseBlurSplit(const std::string& name) {
  for (BlurSplit s : AllBlurSplits()) {
    if (name == BlurSplitName(s)) return s;
  }
  throw UserError("unknown split '" + name + "' (motion, defocus, sb, real)");
}

const std::vector<BlurSplit>& AllBlurSplits() {
  static const std::vector<BlurSplit> kAll = {BlurSplit::kMotion, BlurSplit::kDefocus,
                                              BlurSplit::kSb, BlurSplit::kReal};
  return kAll;
}

void GeneratorPreset::Check() const {
  WSNERF_USER_CHECK(width >= 16 && height >= 16 && width <= 8192 && height <= 8192,
                    "generator preset '", name, "': image size ", width, "x", height,
                    " must be within 16..8192");
  WSNERF_USER_CHECK(test_scenes >= 0 && train_scenes >= 0 && test_scenes + train_scenes >= 1,
                    "generator preset '", name, "': needs at least one scene per split");
  WSNERF_USER_CHECK(motion_subframes >= 1 && motion_subframes % 2 == 1, "generator preset '", name,
                    "': motion_subframes ", motion_subframes, " must be odd (central sub-frame = GT)");
  WSNERF_USER_CHECK(aperture_samples >= 1, "generator preset '", name, "': aperture_samples must be >= 1");
  // 0.05 * scale must stay below MotionSamplerOptions' 0.5 of the width.
  WSNERF_USER_CHECK(motion_blur_scale > 0 && motion_blur_scale < 10, "generator preset '", name,
                    "': motion_blur_scale ", motion_blur_scale, " must be in (0, 10)");
  WSNERF_USER_CHECK(pixel_samples >= 1 && sharp_pixel_samples >= 1 && shadow_samples >= 1,
                    "generator preset '", name, "': sample counts must be >= 1");
}

GeneratorPreset GetGeneratorPreset(const std::string& name) {
  GeneratorPreset p;
  p.name = name;
  if (name == "tiny") {
    // CI: the smallest size on which NIQE has one 96x96 block.
    p.width = 128; p.height = 96;
    p.test_scenes = 1; p.train_scenes = 1;
    p.motion_subframes = 7; p.aperture_samples = 8;
    p.pixel_samples = 1; p.sharp_pixel_samples = 2; p.shadow_samples = 2;
  } else if (name == "quick") {
    p.width = 192; p.height = 128;
    p.test_scenes = 1; p.train_scenes = 2;
    p.motion_subframes = 9; p.aperture_samples = 12;
    p.pixel_samples = 1; p.sharp_pixel_samples = 2; p.shadow_samples = 2;
  } else if (name == "paper") {
    // BlurRF-Synth: 65 training + 10 test scenes per blur type, 600x400, 51 sub-frames.
    p.width = 600; p.height = 400;
    p.test_scenes = 10; p.train_scenes = 65;
    p.motion_subframes = 51; p.aperture_samples = 51;
    p.pixel_samples = 1; p.sharp_pixel_samples = 4; p.shadow_samples = 4;
  } else {
    throw UserError("unknown generator preset '" + name + "' (tiny, quick, paper)");
  }
  return p;
}

void GeneratorOptions::Check() const {
  WSNERF_USER_CHECK(!out_dir.empty(), "generate: --out DIR is required");
  WSNERF_USER_CHECK(!splits.empty(), "generate: no split selected");
  WSNERF_USER_CHECK(threads >= 0, "generate: threads must be >= 0");
  WSNERF_USER_CHECK(num_views >= 9 && num_views <= 1000, "generate: num_views ", num_views,
                    " must be in [9, 1000] (hold=8 needs at least two test views)");
  ResolvedPreset().Check();
}

GeneratorPreset GeneratorOptions::ResolvedPreset() const {
  GeneratorPreset p = GetGeneratorPreset(preset);
  if (width > 0) p.width = width;
  if (height > 0) p.height = height;
  if (test_scenes >= 0) p.test_scenes = test_scenes;
  if (train_scenes >= 0) p.train_scenes = train_scenes;
  if (motion_subframes > 0) p.motion_subframes = motion_subframes;
  if (aperture_samples > 0) p.aperture_samples = aperture_samples;
  if (motion_blur_scale > 0) p.motion_blur_scale = motion_blur_scale;
  return p;
}

Json GenerateOneScene(const std::string& dir, BlurSplit split, bool is_test_scene,
                      uint64_t scene_seed, const GeneratorPreset& preset, int num_views,
                      int threads, bool write_linear_exr) {
  preset.Check();
  using internal::HashCombine;
  using internal::UniformReal;
  const int w = preset.width, h = preset.height;
  const bool real_test = split == BlurSplit::kReal && is_test_scene;
  CreateDirectories(dir + "/blur");
  if (!real_test) {
    CreateDirectories(dir + "/nv");
    CreateDirectories(dir + "/images_test");
  }
  if (write_linear_exr) CreateDirectories(dir + "/linear");

  ProceduralSceneOptions scene_options;
  if (split == BlurSplit::kSb) scene_options.light_power = 1.6;  // more saturated highlights
  ProceduralScene scene = MakeProceduralScene(HashCombine(scene_seed, 1), scene_options);
  std::vector<Camera> cameras = MakeForwardFacingRig(scene, HashCombine(scene_seed, 2), w, h, num_views);
  std::mt19937_64 scene_rng(HashCombine(scene_seed, 3));

  // Auto exposure from a small probe render of the middle view: mean radiance -> 0.3.
  Camera probe = cameras[num_views / 2];
  double probe_scale = std::min(1.0, 48.0 / w);
  Camera small = probe.Scaled(probe_scale);
  small.width = std::max(8, static_cast<int>(std::lround(w * probe_scale)));
  small.height = std::max(8, static_cast<int>(std::lround(h * probe_scale)));
  RayTracerOptions probe_options;
  probe_options.threads = threads;
  probe_options.seed = HashCombine(scene_seed, 4);
  RayTracerOutput probe_render = RenderPinhole(scene, small, probe_options);
  double mean = 0;
  for (float v : probe_render.radiance) mean += v;
  mean /= std::max<size_t>(1, probe_render.radiance.size());
  scene.exposure = std::clamp(0.3 / std::max(mean, 1e-6), 0.05, 50.0);
  double low_light = 1.0;
  if (split == BlurSplit::kReal) {
    low_light = UniformReal(scene_rng, 0.2, 0.45);  // real-like: under-exposed capture
  }
  const double typical_depth = Median(probe_render.depth);
  const double sb_direction = UniformReal(scene_rng, 0, 2 * kPi);  // SB: shared blur direction

  MotionSamplerOptions motion_options;
  if (split == BlurSplit::kSb) {
    motion_options.min_blur_fraction = 0.02;
    motion_options.max_blur_fraction = 0.05;
  }
  motion_options.min_blur_fraction *= preset.motion_blur_scale;
  motion_options.max_blur_fraction *= preset.motion_blur_scale;
  const RealismOptions realism = RealismFor(split);

  Json views = Json::array();
  std::vector<float> min_depth, max_depth;
  Scene out_scene;
  out_scene.root = dir;
  out_scene.name = fs::path(dir).filename().string();
  out_scene.hold = kHold;
  out_scene.color_space = ColorSpace::kSrgb;
  for (int i = 0; i < num_views; ++i) {
    const std::string stem = ViewStem(i);
    const bool test_view = IsHoldTestIndex(i, kHold);
    const Camera& cam = cameras[i];
    const uint64_t view_seed = HashCombine(scene_seed, 100 + static_cast<uint64_t>(i));
    std::mt19937_64 view_rng(view_seed);
    Json record{{"index", i}, {"name", stem}, {"role", test_view ? "test" : "train"}};

    RayTracerOptions sharp_options;
    sharp_options.pixel_samples = preset.sharp_pixel_samples;
    sharp_options.shadow_samples = preset.shadow_samples;
    sharp_options.threads = threads;
    sharp_options.seed = HashCombine(view_seed, 7);

    View view;
    view.name = stem;
    view.camera = cam;
    std::vector<float> depth;
    if (test_view) {
      if (!real_test) {
        RayTracerOutput sharp = RenderPinhole(scene, cam, sharp_options);
        WritePng(dir + "/nv/" + stem + ".png", Gamma(sharp.radiance), w, h);
        if (write_linear_exr) WriteExr(dir + "/linear/sharp_" + stem + ".exr", sharp.radiance, w, h, 3);
        depth = sharp.depth;
        view.image_path = "nv/" + stem + ".png";
      } else {
        RayTracerOptions d = sharp_options;
        d.pixel_samples = 1;
        ProceduralScene dark = scene;
        depth = RenderPinhole(dark, cam, d).depth;  // only for the bounds
      }
    } else {
      std::vector<ExposureSample> samples;
      int central = 0;
      const int m = preset.motion_subframes;
      if (split == BlurSplit::kMotion || split == BlurSplit::kReal) {
        MotionTrajectory tr = SampleMotionTrajectory(view_rng, cam, typical_depth, -1, motion_options);
        samples = MotionSamples(cam.world_from_camera, tr, m);
        central = m / 2;
        record["motion"] = tr.ToJson();
        record["subframes"] = m;
      } else if (split == BlurSplit::kDefocus) {
        DefocusParams df = SampleDefocus(view_rng, scene, cam, 1.0);
        samples = DefocusSamples(cam.world_from_camera, df, preset.aperture_samples);
        record["defocus"] = df.ToJson();
        record["aperture_samples"] = preset.aperture_samples;
      } else {  // SB: motion + defocus with correlated directions
        double dir_rad = std::fmod(sb_direction + internal::Normal(view_rng, 0.0, 0.25) + 4 * kPi, 2 * kPi);
        MotionTrajectory tr = SampleMotionTrajectory(view_rng, cam, typical_depth, dir_rad, motion_options);
        DefocusParams df = SampleDefocus(view_rng, scene, cam, 0.6);
        int n = std::max(m, preset.aperture_samples);
        if (n % 2 == 0) ++n;
        samples = MotionDefocusSamples(cam.world_from_camera, tr, df, n);
        central = n / 2;
        record["motion"] = tr.ToJson();
        record["defocus"] = df.ToJson();
        record["subframes"] = n;
      }
      RayTracerOptions blur_options = sharp_options;
      blur_options.pixel_samples = preset.pixel_samples;
      blur_options.depth_sample = central;
      RayTracerOutput blur = RenderAverage(scene, cam, samples, blur_options);
      if (low_light != 1.0) {
        for (float& v : blur.radiance) v = static_cast<float>(v * low_light);
      }
      RealismRecord rr;
      std::vector<uint8_t> sat;
      std::vector<float> lq = ApplyRealism(blur.radiance, w, h, view_rng, realism, &rr, &sat);
      record["realism"] = rr.ToJson();
      WritePng(dir + "/blur/" + stem + ".png", lq, w, h);
      view.image_path = "blur/" + stem + ".png";
      if (write_linear_exr) {
        WriteExr(dir + "/linear/blur_" + stem + ".exr", blur.radiance, w, h, 3);
        std::vector<float> mask(sat.size() * 3);
        for (size_t k = 0; k < sat.size(); ++k) mask[k * 3] = mask[k * 3 + 1] = mask[k * 3 + 2] = sat[k];
        WritePng(dir + "/linear/sat_" + stem + ".png", mask, w, h);
      }
      if (!real_test) {
        // GT = the central sub-frame (motion) / pinhole render (defocus): the view pose itself.
        RayTracerOutput sharp = RenderPinhole(scene, cam, sharp_options);
        std::vector<float> gt = sharp.radiance;
        if (low_light != 1.0) {
          for (float& v : gt) v = static_cast<float>(v * low_light);
        }
        WritePng(dir + "/images_test/" + stem + ".png", Gamma(gt), w, h);
        if (write_linear_exr) WriteExr(dir + "/linear/sharp_" + stem + ".exr", gt, w, h, 3);
        view.sharp_path = "images_test/" + stem + ".png";
      }
      depth = blur.depth;
    }
    if (write_linear_exr && !depth.empty()) WriteExr(dir + "/linear/depth_" + stem + ".exr", depth, w, h, 1);
    if (!depth.empty()) {
      min_depth.push_back(*std::min_element(depth.begin(), depth.end()));
      max_depth.push_back(*std::max_element(depth.begin(), depth.end()));
    }
    view.role = test_view ? ViewRole::kTest : ViewRole::kTrain;
    out_scene.views.push_back(view);
    views.push_back(record);
  }
  out_scene.near = 0.9 * *std::min_element(min_depth.begin(), min_depth.end());
  out_scene.far = 1.1 * *std::max_element(max_depth.begin(), max_depth.end());

  SceneWriteOptions write_options;
  WriteScenePoseFiles(dir, out_scene, write_options);

  Json j;
  j["split"] = BlurSplitName(split);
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
  j["low_light_factor"] = low_light;
  j["typical_depth"] = typical_depth;
  if (split == BlurSplit::kSb) j["sb_direction_rad"] = sb_direction;
  j["realism_options"] = {{"iso_min", realism.iso_min}, {"iso_max", realism.iso_max},
                          {"alpha_min", realism.alpha_min}, {"alpha_max", realism.alpha_max},
                          {"gamma", realism.gamma}, {"demosaic", "malvar2004"}};
  j["test_gt"] = !real_test;
  j["scene"] = ProceduralSceneJson(scene);
  j["views"] = views;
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
    GenerateOneScene(g.dir, job.split, job.test, scene_seed, preset, options.num_views, options.threads,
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
                 {"shadow_samples", preset.shadow_samples}};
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
