#include "baselines_adapters/layouts.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <random>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/image_io.h"
#include "datasets/colmap_model.h"
#include "datasets/scene_io.h"

namespace wsnerf {
namespace fs = std::filesystem;
namespace {

std::string Padded(int index, int width) {
  std::string s = std::to_string(index);
  if (static_cast<int>(s.size()) < width) s.insert(0, width - s.size(), '0');
  return s;
}

// PNG files are copied byte for byte; anything else (EXR, JPEG, ...) is re-encoded as 8-bit sRGB.
void WritePng(const std::string& src, const std::string& dst) {
  CreateDirectories(fs::path(dst).parent_path().string());
  if (FileExtension(src) == "png") {
    const std::string tmp = dst + ".partial";
    std::error_code ec;
    fs::copy_file(src, tmp, fs::copy_options::overwrite_existing, ec);
    WSNERF_FILE_CHECK(!ec, src, "cannot copy to ", dst, ": ", ec.message());
    fs::rename(tmp, dst);
  } else {
    WriteImage(dst, ToSrgb(ReadImage(src)));
  }
}

void WriteTextFile(const std::string& path, const std::string& text) { WriteFileAtomic(path, text); }

int NearestTrainView(const Scene& scene, int v) {
  int best = -1;
  double best_d = 0;
  for (int t : scene.TrainIndices()) {
    const double d = (scene.views[t].camera.Center() - scene.views[v].camera.Center()).norm();
    if (best < 0 || d < best_d) {
      best = t;
      best_d = d;
    }
  }
  WSNERF_USER_CHECK(best >= 0, "scene '", scene.name, "' has no training views");
  return best;
}

// The image file standing for view v (its own, or the placeholder of a test view without GT).
std::string SourceImage(const Scene& scene, int v, bool* placeholder) {
  const View& view = scene.views[v];
  *placeholder = false;
  if (!view.image_path.empty() && fs::exists(scene.ResolvePath(view.image_path)))
    return scene.ResolvePath(view.image_path);
  WSNERF_USER_CHECK(view.role == ViewRole::kTest, "training view '", view.name, "' of scene '",
                    scene.name, "' has no image");
  *placeholder = true;
  return scene.ResolvePath(scene.views[NearestTrainView(scene, v)].image_path);
}

// Points for a 3DGS initialisation: the scene's own COLMAP model when its images carry our
// poses, else random pixels of the training views lifted to depths uniform in inverse depth
// between near and far, coloured by the (blurry) pixel.
void ColmapPoints(const Scene& scene, const ExportOptions& options, ColmapModel* model,
                  std::string* source) {
  const fs::path sparse = fs::path(scene.root) / "sparse" / "0";
  std::error_code ec;
  if (fs::is_directory(sparse, ec)) {
    try {
      ColmapModel own = ReadColmapModel(sparse.string());
      std::map<std::string, const ColmapImage*> by_stem;
      for (const auto& [id, im] : own.images) by_stem[fs::path(im.name).stem().string()] = &im;
      bool same = !own.points3d.empty();
      for (int t : scene.TrainIndices()) {
        auto it = by_stem.find(scene.views[t].name);
        if (!same || it == by_stem.end()) {
          same = false;
          break;
        }
        const Camera c = ColmapImageCamera(own, *it->second);
        same = (c.world_from_camera - scene.views[t].camera.world_from_camera).cwiseAbs().maxCoeff() < 1e-4;
      }
      if (same) {
        for (const auto& [id, p] : own.points3d) {
          ColmapPoint3D q = p;
          q.track.clear();
          model->points3d[id] = q;
        }
        *source = "scene-model";
        return;
      }
    } catch (const UserError&) {
      // An unreadable model of the scene is not ours to fix: sample instead.
    }
  }
  const std::vector<int> train = scene.TrainIndices();
  const int per_view = std::max(1, options.frustum_points / static_cast<int>(train.size()));
  std::mt19937_64 rng(options.seed * 0x9E3779B97F4A7C15ull + 17);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double near = std::max(scene.near, 1e-6), far = std::max(scene.far, near * 1.001);
  uint64_t id = 1;
  for (int t : train) {
    const View& view = scene.views[t];
    const Image image = ToSrgb(ReadImage(scene.ResolvePath(view.image_path)));
    const at::Tensor data = image.data.contiguous();
    const float* px = data.data_ptr<float>();
    const int64_t h = image.Height(), w = image.Width(), ch = data.size(2);
    for (int k = 0; k < per_view; ++k) {
      const double u = unit(rng) * view.camera.width, v = unit(rng) * view.camera.height;
      const double inv = 1.0 / far + unit(rng) * (1.0 / near - 1.0 / far);
      const Eigen::Vector2d xy = view.camera.PixelToNormalized({u, v});
      const Eigen::Vector3d local(xy.x() / inv, xy.y() / inv, 1.0 / inv);
      ColmapPoint3D p;
      p.point3d_id = id++;
      p.xyz = view.camera.Rotation() * local + view.camera.Center();
      const int64_t x = std::min<int64_t>(w - 1, static_cast<int64_t>(u * w / view.camera.width));
      const int64_t y = std::min<int64_t>(h - 1, static_cast<int64_t>(v * h / view.camera.height));
      for (int c = 0; c < 3; ++c) {
        const float value = px[(y * w + x) * ch + std::min<int64_t>(c, ch - 1)];
        p.rgb[c] = static_cast<uint8_t>(std::lround(std::clamp(value, 0.0f, 1.0f) * 255.0f));
      }
      model->points3d[p.point3d_id] = p;
    }
  }
  *source = "frustum-samples";
}

// Where an export goes and how its files are named.
struct ExportTarget {
  const Scene& scene;
  fs::path data;
  std::string context;  // what the errors say is being exported
  int width;            // of the zero-padded view index in file names
  std::string FileName(int v) const { return Padded(v, width) + ".png"; }
};

// One manifest entry per view (file names are the layout's to set); the image file standing for
// each view.
std::vector<std::string> ListViews(const Scene& scene, ExportManifest* manifest) {
  std::vector<std::string> sources(scene.views.size());
  int k_test = 0;
  for (size_t v = 0; v < scene.views.size(); ++v) {
    bool ph = false;
    sources[v] = SourceImage(scene, static_cast<int>(v), &ph);
    ExportedView e;
    e.name = scene.views[v].name;
    e.index = static_cast<int>(v);
    e.test = scene.views[v].role == ViewRole::kTest ? k_test++ : -1;
    e.placeholder = ph;
    manifest->views.push_back(e);
  }
  return sources;
}

void ExportLlff(const ExportTarget& target, const std::vector<std::string>& sources, bool bad,
                ExportManifest* manifest) {
  const Scene& scene = target.scene;
  const fs::path& data = target.data;
  const std::vector<int> train = scene.TrainIndices();
  const int n = static_cast<int>(scene.views.size());
  if (bad) {
    // BAD-NeRF initialises the novel-view poses from training poses arange(0, N_train,
    // llffhold-1) and compares them with the sharp images arange(0, N, llffhold) of images_1/.
    WSNERF_USER_CHECK(scene.hold >= 2, target.context, ": BAD-NeRF needs hold >= 2");
    const int init = (static_cast<int>(train.size()) + scene.hold - 2) / (scene.hold - 1);
    const size_t num_test = scene.TestIndices().size();
    WSNERF_USER_CHECK(init == static_cast<int>(num_test), target.context, ": BAD-NeRF would start ",
                      init, " novel-view poses from training views 0, ", scene.hold - 1,
                      ", ... for ", num_test, " test views (", n, " views, hold=", scene.hold,
                      "): its novel-view test cannot run on this split");
  }
  for (int v = 0; v < n; ++v) {
    const std::string file = target.FileName(v);
    WritePng(sources[v], (data / "images_1" / file).string());
    manifest->views[v].file = "images_1/" + file;
    const bool train_view = scene.views[v].role == ViewRole::kTrain;
    if (!bad || train_view) WritePng(sources[v], (data / "images" / file).string());
    if (bad && train_view) {
      const std::string sharp = scene.views[v].sharp_path.empty()
                                    ? sources[v]
                                    : scene.ResolvePath(scene.views[v].sharp_path);
      WritePng(sharp, (data / "images_test" / file).string());
    }
  }
  Scene rows = scene;
  if (bad) {
    rows.views.clear();
    for (int t : train) rows.views.push_back(scene.views[t]);
  }
  WritePosesBounds((data / "poses_bounds.npy").string(), rows);
  WriteTextFile((data / "llffhold").string(), std::to_string(scene.hold) + "\n");
}

void ExportColmap(const ExportTarget& target, const std::vector<std::string>& sources,
                  const ExportOptions& options, ExportManifest* manifest) {
  const Scene& scene = target.scene;
  ColmapModel model;
  std::map<std::string, uint32_t> camera_ids;
  for (int v = 0; v < static_cast<int>(scene.views.size()); ++v) {
    const Camera& c = scene.views[v].camera;
    WSNERF_USER_CHECK(c.distortion.IsZero(), target.context, ": view '", scene.views[v].name,
                      "' has lens distortion; the 3DGS readers take PINHOLE cameras only "
                      "(undistort the scene first)");
    ColmapCamera cam = ColmapCameraFromCamera(c, 0);
    std::string key = std::to_string(cam.width) + "x" + std::to_string(cam.height);
    for (double p : cam.params) key += "," + std::to_string(p);
    auto it = camera_ids.find(key);
    if (it == camera_ids.end()) {
      const uint32_t id = static_cast<uint32_t>(camera_ids.size() + 1);
      it = camera_ids.emplace(key, id).first;
      cam.camera_id = id;
      model.cameras[id] = cam;
    }
    ColmapImage im;
    im.image_id = static_cast<uint32_t>(v + 1);
    im.camera_id = it->second;
    im.name = target.FileName(v);
    ColmapPoseFromCamera(c, &im.camera_from_world_q, &im.camera_from_world_t);
    model.images[im.image_id] = im;
    WritePng(sources[v], (target.data / "images" / target.FileName(v)).string());
    manifest->views[v].file = "images/" + target.FileName(v);
  }
  ColmapPoints(scene, options, &model, &manifest->points_source);
  WriteColmapModel((target.data / "sparse" / "0").string(), model, /*binary=*/true);
  WriteHoldFile(target.data.string(), scene.hold);
}

void ExportBlurRf(const ExportTarget& target, const std::vector<std::string>& sources,
                  ExportManifest* manifest) {
  const Scene& scene = target.scene;
  Scene out = scene;
  out.root = target.data.string();
  for (int v = 0; v < static_cast<int>(scene.views.size()); ++v) {
    const bool test_view = scene.views[v].role == ViewRole::kTest;
    const std::string rel = std::string(test_view ? "nv/" : "blur/") + target.FileName(v);
    WritePng(sources[v], (target.data / rel).string());
    manifest->views[v].file = rel;
    out.views[v].image_path = (target.data / rel).string();
    out.views[v].name = Padded(v, target.width);
    out.views[v].sharp_path.clear();
  }
  SceneWriteOptions write;
  write.poses_bounds = true;
  write.transforms_json = true;
  write.hold_file = true;
  WriteScenePoseFiles(target.data.string(), out, write);
}

}  // namespace

void ExportOptions::Check() const {
  WSNERF_USER_CHECK(frustum_points >= 1, "export: frustum_points must be >= 1");
}

int ExportIndexWidth(int num_views) {
  return std::max<int>(3, static_cast<int>(std::to_string(std::max(0, num_views - 1)).size()));
}

Json ExportManifest::ToJson() const {
  Json v = Json::array();
  for (const ExportedView& e : views) {
    v.push_back({{"name", e.name}, {"index", e.index}, {"test", e.test}, {"file", e.file},
                 {"placeholder", e.placeholder}});
  }
  Json j = {{"layout", layout}, {"data_dir", data_dir}, {"hold", hold}, {"views", v}};
  if (!points_source.empty()) j["points_source"] = points_source;
  return j;
}

ExportManifest ExportManifest::FromJson(const Json& j, const std::string& path) {
  ExportManifest m;
  try {
    m.layout = j.at("layout").get<std::string>();
    m.data_dir = j.at("data_dir").get<std::string>();
    m.hold = j.at("hold").get<int>();
    m.points_source = j.value("points_source", std::string());
    for (const Json& e : j.at("views")) {
      m.views.push_back({e.at("name").get<std::string>(), e.at("index").get<int>(),
                         e.at("test").get<int>(), e.at("file").get<std::string>(),
                         e.at("placeholder").get<bool>()});
    }
  } catch (const Json::exception& e) {
    throw FileError(path, std::string("not an export manifest: ") + e.what());
  }
  return m;
}

ExportManifest ExportSceneLayout(const Scene& scene, const std::string& data_dir_in,
                                 const ExportOptions& options) {
  options.Check();
  scene.Check();
  const std::string layout_name = AdapterLayoutName(options.layout);
  const std::string context = "export " + layout_name + " of scene '" + scene.name + "'";
  WSNERF_USER_CHECK(scene.hold > 0 && !scene.TestIndices().empty(), context,
                    ": the scene has no test views (hold=", scene.hold, ")");
  WSNERF_USER_CHECK(!scene.TrainIndices().empty(), context, ": the scene has no training views");
  const fs::path data = fs::absolute(data_dir_in).lexically_normal();
  std::error_code ec;
  WSNERF_USER_CHECK(!fs::exists(data, ec) || fs::is_empty(data, ec), context, ": ", data.string(),
                    " exists and is not empty");
  CreateDirectories(data.string());

  ExportManifest manifest;
  manifest.layout = layout_name;
  manifest.data_dir = data.string();
  manifest.hold = scene.hold;
  const ExportTarget target{scene, data, context,
                            ExportIndexWidth(static_cast<int>(scene.views.size()))};
  const std::vector<std::string> sources = ListViews(scene, &manifest);
  switch (options.layout) {
    case AdapterLayout::kLlff:
    case AdapterLayout::kLlffBadNerf:
      ExportLlff(target, sources, options.layout == AdapterLayout::kLlffBadNerf, &manifest);
      break;
    case AdapterLayout::kColmap: ExportColmap(target, sources, options, &manifest); break;
    case AdapterLayout::kBlurRf: ExportBlurRf(target, sources, &manifest); break;
  }
  return manifest;
}

}  // namespace wsnerf
