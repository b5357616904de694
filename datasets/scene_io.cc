#include "datasets/scene_io.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/json_config.h"
#include "core/npy.h"
#include "datasets/colmap_model.h"

namespace wsnerf {
namespace {

namespace fs = std::filesystem;

bool IsDir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}
bool IsFile(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool IsImageExtension(const std::string& ext) {
  static const std::set<std::string> kExt = {".png", ".jpg", ".jpeg", ".exr", ".bmp", ".tif", ".tiff"};
  return kExt.count(Lower(ext)) != 0;
}

// hold=<k> marker file; -1 when absent.
int ReadHoldMarker(const std::string& dir) {
  int hold = -1;
  std::string found;
  for (const auto& entry : fs::directory_iterator(dir)) {
    std::string name = entry.path().filename().string();
    if (name.rfind("hold=", 0) != 0) continue;
    WSNERF_FILE_CHECK(found.empty(), dir, "two hold markers: ", found, " and ", name);
    found = name;
    std::string value = name.substr(5);
    WSNERF_FILE_CHECK(!value.empty() && value.find_first_not_of("0123456789") == std::string::npos,
                      (fs::path(dir) / name).string(), "hold marker must be hold=<integer>");
    hold = std::stoi(value);
  }
  return hold;
}

int ReadLlffHoldFile(const std::string& dir) {
  fs::path p = fs::path(dir) / "llffhold";
  if (!IsFile(p)) return -1;
  std::string s = ReadFileToString(p.string());
  s.erase(std::remove_if(s.begin(), s.end(), [](unsigned char c) { return std::isspace(c); }), s.end());
  WSNERF_FILE_CHECK(!s.empty() && s.find_first_not_of("0123456789") == std::string::npos, p.string(),
                    "must hold one non-negative integer");
  return std::stoi(s);
}

int ResolveHold(const std::string& dir, const SceneReadOptions& options, int json_hold) {
  if (options.hold >= 0) return options.hold;
  int h = ReadHoldMarker(dir);
  if (h >= 0) return h;
  h = ReadLlffHoldFile(dir);
  if (h >= 0) return h;
  if (json_hold >= 0) return json_hold;
  return 8;
}

std::string FindSharpImage(const std::string& dir, const std::string& stem) {
  fs::path folder = fs::path(dir) / "images_test";
  if (!IsDir(folder)) return "";
  for (const char* ext : {".png", ".jpg", ".jpeg", ".exr", ".PNG", ".JPG"}) {
    fs::path p = folder / (stem + ext);
    if (IsFile(p)) return p.string();
  }
  return "";
}

void FillSharpPaths(const std::string& dir, Scene* scene) {
  for (View& v : scene->views) {
    if (v.role == ViewRole::kTrain) v.sharp_path = FindSharpImage(dir, v.name);
  }
}

Camera DefaultCamera(const std::string& image_path) {
  Image im = ReadImage(image_path);
  Camera c;
  c.width = static_cast<int>(im.Width());
  c.height = static_cast<int>(im.Height());
  c.fx = c.fy = 1.2 * std::max(c.width, c.height);
  c.cx = 0.5 * c.width;
  c.cy = 0.5 * c.height;
  return c;
}

void CheckImages(const Scene& scene, const SceneReadOptions& options) {
  for (const View& v : scene.views) {
    if (v.image_path.empty()) continue;
    std::string path = scene.ResolvePath(v.image_path);
    if (options.check_images) {
      WSNERF_FILE_CHECK(IsFile(path), path, "image of view '", v.name, "' does not exist");
    }
    if (options.check_image_sizes) {
      Image im = ReadImage(path);
      WSNERF_FILE_CHECK(im.Width() == v.camera.width && im.Height() == v.camera.height, path,
                        "image is ", im.Width(), "x", im.Height(), " but its camera says ",
                        v.camera.width, "x", v.camera.height);
    }
  }
}

std::string Stem(const std::string& path) { return fs::path(path).stem().string(); }

std::string RelativeTo(const std::string& path, const std::string& base) {
  fs::path p = fs::absolute(path).lexically_normal();
  fs::path b = fs::absolute(base).lexically_normal();
  fs::path rel = p.lexically_relative(b);
  return rel.empty() ? p.string() : rel.string();
}

// Reads poses from a COLMAP model for the given view names (stems); unregistered views are
// reported.
std::map<std::string, Camera> ColmapCamerasByStem(const std::string& sparse_dir, double* near,
                                                  double* far) {
  ColmapModel model = ReadColmapModel(sparse_dir);
  std::map<std::string, Camera> out;
  std::vector<uint32_t> ids;
  for (const auto& [id, im] : model.images) {
    out[Stem(im.name)] = ColmapImageCamera(model, im);
    ids.push_back(id);
  }
  std::vector<double> n, f;
  ColmapDepthBounds(model, ids, &n, &f);
  *near = n.empty() ? 0.1 : *std::min_element(n.begin(), n.end());
  *far = f.empty() ? 100.0 : *std::max_element(f.begin(), f.end());
  return out;
}

std::string ColmapSparseDir(const std::string& dir) {
  fs::path p0 = fs::path(dir) / "sparse" / "0";
  if (IsDir(p0)) return p0.string();
  fs::path p = fs::path(dir) / "sparse";
  if (IsFile(p / "cameras.bin") || IsFile(p / "cameras.txt")) return p.string();
  return "";
}

void SetBounds(Scene* scene, const std::vector<double>& near, const std::vector<double>& far) {
  if (near.empty()) return;
  scene->near = *std::min_element(near.begin(), near.end());
  scene->far = *std::max_element(far.begin(), far.end());
}

// --- BlurRF -------------------------------------------------------------------------------
// The image files of a BlurRF scene: blurry training views in blur/, sharp test views in nv/
// (absent in some real scenes), one stem per view across both.
struct BlurRfImages {
  std::vector<ImageFileEntry> blur, nv;
  bool has_nv = false;
  std::map<std::string, std::string> by_stem;  // stem -> path
  std::set<std::string> nv_stems;
};

BlurRfImages ListBlurRfImages(const fs::path& root) {
  BlurRfImages images;
  images.blur = ListImageFiles((root / "blur").string());
  WSNERF_FILE_CHECK(!images.blur.empty(), (root / "blur").string(), "no images");
  images.has_nv = IsDir(root / "nv");
  if (images.has_nv) images.nv = ListImageFiles((root / "nv").string());
  for (const ImageFileEntry& e : images.blur) images.by_stem[e.stem] = e.path;
  for (const ImageFileEntry& e : images.nv) {
    WSNERF_FILE_CHECK(images.by_stem.count(e.stem) == 0, e.path, "stem '", e.stem,
                      "' appears in both blur/ and nv/");
    images.by_stem[e.stem] = e.path;
    images.nv_stems.insert(e.stem);
  }
  return images;
}

// kAuto resolves to the first pose file present: poses_bounds.npy, transforms.json, a COLMAP
// model (kAuto again when there is none). A poses_bounds.npy whose rows do not match the images
// yields to a transforms.json beside it: its frames name their images, where rows can only be
// paired with images by order.
PoseSource ChooseBlurRfPoseSource(const fs::path& root, PoseSource requested, size_t num_images,
                                  const std::string& sparse) {
  if (requested != PoseSource::kAuto) return requested;
  const bool has_pb = IsFile(root / "poses_bounds.npy");
  const bool has_tj = IsFile(root / "transforms.json");
  if (has_pb) {
    PosesBoundsFile pb = ReadPosesBounds((root / "poses_bounds.npy").string());
    return (pb.cameras.size() == num_images || !has_tj) ? PoseSource::kPosesBounds
                                                        : PoseSource::kTransformsJson;
  }
  if (has_tj) return PoseSource::kTransformsJson;
  if (!sparse.empty()) return PoseSource::kColmap;
  return PoseSource::kAuto;
}

// The view names of the rows of a poses_bounds.npy that also covers test views whose images are
// absent (no nv/): the hold rule says which rows those are, named by their index zero-padded to
// the width of the blurry stems; the other rows take the blurry stems in order.
std::vector<std::string> StemsFromHoldRule(const std::string& path, size_t rows,
                                           const std::vector<ImageFileEntry>& blur, int hold) {
  std::vector<std::string> full;
  size_t b = 0;
  const size_t width = blur.front().stem.size();
  for (size_t i = 0; i < rows; ++i) {
    if (IsHoldTestIndex(static_cast<int>(i), hold)) {
      std::string s = std::to_string(i);
      full.push_back(std::string(width > s.size() ? width - s.size() : 0, '0') + s);
    } else {
      WSNERF_FILE_CHECK(b < blur.size(), path, rows, " rows but only ", blur.size(),
                        " blurry views for hold=", hold);
      full.push_back(blur[b++].stem);
    }
  }
  WSNERF_FILE_CHECK(b == blur.size(), path, rows, " rows do not match ", blur.size(),
                    " blurry views for hold=", hold);
  return full;
}

void AddPosesBoundsViews(const fs::path& root, const BlurRfImages& images, Scene* scene) {
  const std::string path = (root / "poses_bounds.npy").string();
  PosesBoundsFile pb = ReadPosesBounds(path);
  std::vector<std::string> stems;
  for (const auto& [stem, p] : images.by_stem) stems.push_back(stem);
  if (pb.cameras.size() != stems.size()) {
    WSNERF_FILE_CHECK(!images.has_nv || images.nv.empty(), path, pb.cameras.size(), " rows but ",
                      stems.size(), " images in blur/ and nv/");
    stems = StemsFromHoldRule(path, pb.cameras.size(), images.blur, scene->hold);
  }
  for (size_t i = 0; i < stems.size(); ++i) {
    View v;
    v.name = stems[i];
    auto it = images.by_stem.find(stems[i]);
    v.image_path = it == images.by_stem.end() ? "" : it->second;
    v.camera = pb.cameras[i];
    scene->views.push_back(v);
  }
  SetBounds(scene, pb.near, pb.far);
}

void AddTransformsViews(const fs::path& root, const BlurRfImages& images, const TransformsFile& tj,
                        Scene* scene) {
  const std::string path = (root / "transforms.json").string();
  std::vector<TransformsFrame> frames = tj.frames;
  std::sort(frames.begin(), frames.end(), [](const TransformsFrame& a, const TransformsFrame& b) {
    return Stem(a.file_path) < Stem(b.file_path);
  });
  std::set<std::string> covered;
  for (const TransformsFrame& f : frames) {
    View v;
    v.name = Stem(f.file_path);
    auto it = images.by_stem.find(v.name);
    v.image_path = it == images.by_stem.end() ? "" : it->second;
    v.camera = f.camera;
    covered.insert(v.name);
    scene->views.push_back(v);
  }
  for (const auto& [stem, p] : images.by_stem) {
    WSNERF_FILE_CHECK(covered.count(stem), path, "no frame for image ", p);
  }
  if (tj.near > 0 && tj.far > tj.near) {
    scene->near = tj.near;
    scene->far = tj.far;
  }
}

// Every image needs a registered pose: a view left out would silently shift the hold split.
void AddColmapViews(const std::string& dir, const std::string& sparse, const BlurRfImages& images,
                    Scene* scene) {
  WSNERF_FILE_CHECK(!sparse.empty(), dir, "no sparse/0 COLMAP model");
  double near, far;
  std::map<std::string, Camera> cams = ColmapCamerasByStem(sparse, &near, &far);
  std::vector<std::string> missing;
  for (const auto& [stem, p] : images.by_stem) {
    auto it = cams.find(stem);
    if (it == cams.end()) {
      missing.push_back(stem);
      continue;
    }
    View v;
    v.name = stem;
    v.image_path = p;
    v.camera = it->second;
    scene->views.push_back(v);
  }
  if (!missing.empty()) {
    std::string list;
    for (const std::string& m : missing) list += (list.empty() ? "" : ", ") + m;
    WSNERF_FILE_CHECK(false, sparse, missing.size(),
                      " view(s) not registered in the model: ", list);
  }
  scene->near = near;
  scene->far = far;
}

// A scene read before `wsnerf colmap` has run on it (options.require_poses false): every view
// gets one guessed camera from the first image's size.
void AddUnposedViews(const std::string& dir, const SceneReadOptions& options,
                     const BlurRfImages& images, Scene* scene) {
  WSNERF_FILE_CHECK(!options.require_poses, dir,
                    "BlurRF scene without poses: expected poses_bounds.npy, transforms.json or "
                    "sparse/0 (run `wsnerf colmap --scene ", dir, "`)");
  Camera base = DefaultCamera(images.by_stem.begin()->second);
  for (const auto& [stem, p] : images.by_stem) {
    View v;
    v.name = stem;
    v.image_path = p;
    v.camera = base;
    scene->views.push_back(v);
  }
  scene->near = 0.1;
  scene->far = 100.0;
}

// The folders must agree with the hold split: blurry views are training views and nv/ views
// test views.
void CheckBlurRfRoles(const std::string& dir, const BlurRfImages& images, const Scene& scene) {
  std::set<std::string> blur_stems;
  for (const ImageFileEntry& e : images.blur) blur_stems.insert(e.stem);
  for (const View& v : scene.views) {
    if (v.role == ViewRole::kTest && blur_stems.count(v.name)) {
      throw FileError(images.by_stem.at(v.name),
                      "blurry view lies on a test index of hold=" + std::to_string(scene.hold) +
                          " (expected it in nv/)");
    }
    if (v.role == ViewRole::kTrain && images.nv_stems.count(v.name)) {
      throw FileError(
          images.by_stem.at(v.name),
          "sharp nv/ view lies on a training index of hold=" + std::to_string(scene.hold));
    }
    if (v.role == ViewRole::kTrain && v.image_path.empty()) {
      throw FileError(dir, "training view '" + v.name + "' has no image in blur/");
    }
  }
}

Scene ReadBlurRf(const std::string& dir, const SceneReadOptions& options) {
  const fs::path root(dir);
  const BlurRfImages images = ListBlurRfImages(root);
  const std::string sparse = ColmapSparseDir(dir);
  const PoseSource source =
      ChooseBlurRfPoseSource(root, options.pose_source, images.by_stem.size(), sparse);
  // Read before the hold is resolved: transforms.json may carry it (llffhold).
  TransformsFile tj;
  if (source == PoseSource::kTransformsJson) {
    tj = ReadTransformsJson((root / "transforms.json").string());
  }
  Scene scene;
  scene.root = fs::absolute(root).lexically_normal().string();
  scene.name = fs::absolute(root).lexically_normal().filename().string();
  scene.hold = ResolveHold(dir, options, source == PoseSource::kTransformsJson ? tj.llffhold : -1);

  switch (source) {
    case PoseSource::kPosesBounds: AddPosesBoundsViews(root, images, &scene); break;
    case PoseSource::kTransformsJson: AddTransformsViews(root, images, tj, &scene); break;
    case PoseSource::kColmap: AddColmapViews(dir, sparse, images, &scene); break;
    case PoseSource::kAuto: AddUnposedViews(dir, options, images, &scene); break;
  }
  ApplyHoldSplit(&scene, scene.hold);
  CheckBlurRfRoles(dir, images, scene);
  FillSharpPaths(dir, &scene);
  return scene;
}

// --- LLFF ------------------------------------------------------------------------------------
Scene ReadLlff(const std::string& dir, const SceneReadOptions& options) {
  const fs::path root(dir);
  const std::string pb_path = (root / "poses_bounds.npy").string();
  PosesBoundsFile pb = ReadPosesBounds(pb_path);
  int factor = options.factor;
  fs::path images;
  if (factor > 0) {
    images = root / ("images_" + std::to_string(factor));
  } else if (IsDir(root / "images_1")) {
    images = root / "images_1";
    factor = 1;
  } else {
    images = root / "images";
    factor = 1;
  }
  WSNERF_FILE_CHECK(IsDir(images), images.string(), "image folder missing (LLFF scene, factor ",
                    factor, ")");
  std::vector<ImageFileEntry> files = ListImageFiles(images.string());
  WSNERF_FILE_CHECK(files.size() == pb.cameras.size(), images.string(), "holds ", files.size(),
                    " images but ", pb_path, " has ", pb.cameras.size(), " rows");
  Scene scene;
  scene.root = fs::absolute(root).lexically_normal().string();
  scene.name = fs::absolute(root).lexically_normal().filename().string();
  scene.hold = ResolveHold(dir, options, -1);
  for (size_t i = 0; i < files.size(); ++i) {
    View v;
    v.name = files[i].stem;
    v.image_path = files[i].path;
    v.camera = factor == 1 ? pb.cameras[i] : pb.cameras[i].Scaled(1.0 / factor);
    if (factor != 1) {
      // LLFF images_<k> are rounded sizes; the rounding follows the files.
      v.camera.width = static_cast<int>(std::lround(pb.cameras[i].width / double(factor)));
      v.camera.height = static_cast<int>(std::lround(pb.cameras[i].height / double(factor)));
    }
    scene.views.push_back(v);
  }
  SetBounds(&scene, pb.near, pb.far);
  ApplyHoldSplit(&scene, scene.hold);
  FillSharpPaths(dir, &scene);
  return scene;
}

// --- transforms.json ------------------------------------------------------------------------
Scene ReadTransformsScene(const std::string& dir) {
  const fs::path root(dir);
  TransformsFile tj = ReadTransformsJson((root / "transforms.json").string());
  std::vector<TransformsFrame> frames = tj.frames;
  // Sorted by file name (then path), as the hold rule of Deblur-NeRF/BlurRF expects; a BlurRF
  // transforms.json lists blur/ and nv/ files that interleave by name.
  std::stable_sort(frames.begin(), frames.end(), [](const TransformsFrame& a, const TransformsFrame& b) {
    const std::string sa = fs::path(a.file_path).filename().string();
    const std::string sb = fs::path(b.file_path).filename().string();
    return sa != sb ? sa < sb : a.file_path < b.file_path;
  });
  Scene scene;
  scene.root = fs::absolute(root).lexically_normal().string();
  scene.name = fs::absolute(root).lexically_normal().filename().string();
  SceneReadOptions o;
  scene.hold = -1;
  for (const TransformsFrame& f : frames) {
    View v;
    v.name = Stem(f.file_path);
    fs::path p = root / f.file_path;
    if (!IsFile(p) && p.extension().empty() && IsFile(p.string() + ".png")) p += ".png";
    v.image_path = p.lexically_normal().string();
    v.camera = f.camera;
    scene.views.push_back(v);
  }
  if (tj.near > 0 && tj.far > tj.near) {
    scene.near = tj.near;
    scene.far = tj.far;
  } else {
    scene.near = 0.01;
    scene.far = 100.0;
  }
  scene.hold = tj.llffhold;
  if (!tj.test_gt) {
    // Written by our generator for the real-like split: test views have no image.
    for (View& v : scene.views) {
      if (!IsFile(v.image_path)) v.image_path.clear();
    }
  }
  return scene;
}

// --- COLMAP ----------------------------------------------------------------------------------
Scene ReadColmapScene(const std::string& dir) {
  const fs::path root(dir);
  const std::string sparse = ColmapSparseDir(dir);
  WSNERF_FILE_CHECK(!sparse.empty(), dir, "no sparse/0 COLMAP model");
  ColmapModel model = ReadColmapModel(sparse);
  WSNERF_FILE_CHECK(!model.images.empty(), sparse, "the model has no registered images");
  std::vector<const ColmapImage*> images;
  for (const auto& [id, im] : model.images) images.push_back(&im);
  std::sort(images.begin(), images.end(),
            [](const ColmapImage* a, const ColmapImage* b) { return a->name < b->name; });
  Scene scene;
  scene.root = fs::absolute(root).lexically_normal().string();
  scene.name = fs::absolute(root).lexically_normal().filename().string();
  std::vector<uint32_t> ids;
  for (const ColmapImage* im : images) {
    View v;
    v.name = Stem(im->name);
    v.image_path = (root / "images" / im->name).lexically_normal().string();
    v.camera = ColmapImageCamera(model, *im);
    scene.views.push_back(v);
    ids.push_back(im->image_id);
  }
  std::vector<double> near, far;
  ColmapDepthBounds(model, ids, &near, &far);
  SetBounds(&scene, near, far);
  return scene;
}

Json PoseJson(const Eigen::Matrix4d& m) {
  Json rows = Json::array();
  for (int r = 0; r < 4; ++r) rows.push_back(Json::array({m(r, 0), m(r, 1), m(r, 2), m(r, 3)}));
  return rows;
}

double JsonNumber(const Json& j, const char* key, const std::string& path, const std::string& where) {
  auto it = j.find(key);
  WSNERF_FILE_CHECK(it != j.end(), path, where, ": missing '", key, "'");
  WSNERF_FILE_CHECK(it->is_number(), path, where, ": '", key, "' must be a number");
  double v = it->get<double>();
  WSNERF_FILE_CHECK(std::isfinite(v), path, where, ": '", key, "' is not finite");
  return v;
}

}  // namespace

std::string SceneFormatName(SceneFormat format) {
  return EnumName(format);
}

SceneFormat ParseSceneFormat(const std::string& name) {
  return ParseEnum<SceneFormat>(name, "scene format");
}

std::string PoseSourceName(PoseSource source) {
  return EnumName(source);
}

PoseSource ParsePoseSource(const std::string& name) {
  return ParseEnum<PoseSource>(name, "pose source");
}

void SceneReadOptions::Check() const {
  WSNERF_USER_CHECK(factor >= 0, "scene reader: factor must be >= 0");
  WSNERF_USER_CHECK(hold >= -1, "scene reader: hold must be >= -1");
}

std::vector<ImageFileEntry> ListImageFiles(const std::string& dir) {
  WSNERF_FILE_CHECK(IsDir(dir), dir, "not a folder");
  std::vector<ImageFileEntry> files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    if (!IsImageExtension(entry.path().extension().string())) continue;
    files.push_back({entry.path().stem().string(), entry.path().string()});
  }
  std::sort(files.begin(), files.end(),
            [](const ImageFileEntry& a, const ImageFileEntry& b) { return a.path < b.path; });
  for (size_t i = 1; i < files.size(); ++i) {
    WSNERF_FILE_CHECK(files[i].stem != files[i - 1].stem, files[i].path, "two images with stem '",
                      files[i].stem, "'");
  }
  return files;
}

SceneFormat DetectSceneFormat(const std::string& dir) {
  const fs::path root(dir);
  WSNERF_FILE_CHECK(IsDir(root), dir, "scene folder does not exist");
  if (IsDir(root / "blur")) return SceneFormat::kBlurRf;
  if (IsFile(root / "poses_bounds.npy")) return SceneFormat::kLlff;
  if (IsFile(root / "transforms.json")) return SceneFormat::kTransformsJson;
  if (!ColmapSparseDir(dir).empty()) return SceneFormat::kColmap;
  throw FileError(dir, "no known scene layout: expected blur/ (BlurRF), poses_bounds.npy (LLFF), "
                       "transforms.json (nerfstudio) or sparse/0 (COLMAP)");
}

Scene ReadScene(const std::string& dir_in, const SceneReadOptions& options) {
  options.Check();
  WSNERF_FILE_CHECK(IsDir(dir_in), dir_in, "scene folder does not exist");
  // Absolute paths throughout, so that image paths resolve from any working directory.
  const std::string dir = fs::absolute(dir_in).lexically_normal().string();
  SceneFormat format = options.format == SceneFormat::kAuto ? DetectSceneFormat(dir) : options.format;
  Scene scene;
  switch (format) {
    case SceneFormat::kBlurRf:
      scene = ReadBlurRf(dir, options);
      break;
    case SceneFormat::kLlff:
      scene = ReadLlff(dir, options);
      break;
    case SceneFormat::kTransformsJson: {
      scene = ReadTransformsScene(dir);
      scene.hold = ResolveHold(dir, options, scene.hold);
      ApplyHoldSplit(&scene, scene.hold);
      FillSharpPaths(dir, &scene);
      break;
    }
    case SceneFormat::kColmap: {
      scene = ReadColmapScene(dir);
      scene.hold = ResolveHold(dir, options, -1);
      ApplyHoldSplit(&scene, scene.hold);
      FillSharpPaths(dir, &scene);
      break;
    }
    case SceneFormat::kAuto:
      break;
  }
  for (View& v : scene.views) {
    if (v.image_path.empty() && v.role == ViewRole::kTrain) {
      throw FileError(dir, "training view '" + v.name + "' has no image");
    }
  }
  CheckImages(scene, options);
  try {
    scene.Check();
  } catch (const FileError&) {
    throw;
  } catch (const UserError& e) {
    throw FileError(dir, e.what());
  }
  return scene;
}

// --- poses_bounds.npy -----------------------------------------------------------------------
PosesBoundsFile ReadPosesBounds(const std::string& path) {
  at::Tensor t = ReadNpy(path);
  WSNERF_FILE_CHECK(t.dim() == 2 && t.size(1) == 17, path, "expected shape (N, 17), got ",
                    t.sizes());
  WSNERF_FILE_CHECK(t.size(0) >= 1, path, "no rows");
  t = t.to(at::kDouble).contiguous();
  const double* d = t.data_ptr<double>();
  PosesBoundsFile out;
  for (int64_t i = 0; i < t.size(0); ++i) {
    const double* row = d + i * 17;
    for (int k = 0; k < 17; ++k) {
      WSNERF_FILE_CHECK(std::isfinite(row[k]), path, "row ", i, " column ", k, " is not finite");
    }
    Eigen::Matrix<double, 3, 4> llff;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) llff(r, c) = row[r * 5 + c];
    }
    double h = row[4], w = row[9], f = row[14];
    WSNERF_FILE_CHECK(IsRotation(llff.block<3, 3>(0, 0), 1e-4), path, "row ", i,
                      ": the 3x3 block is not a rotation");
    WSNERF_FILE_CHECK(h >= 1 && w >= 1 && f > 0 && std::abs(h - std::round(h)) < 1e-3 &&
                          std::abs(w - std::round(w)) < 1e-3,
                      path, "row ", i, ": bad hwf (", h, ", ", w, ", ", f, ")");
    double near = row[15], far = row[16];
    WSNERF_FILE_CHECK(near > 0 && far > near, path, "row ", i, ": bounds must satisfy 0 < near < far (",
                      near, ", ", far, ")");
    Camera c;
    c.width = static_cast<int>(std::lround(w));
    c.height = static_cast<int>(std::lround(h));
    c.fx = c.fy = f;
    c.cx = 0.5 * c.width;
    c.cy = 0.5 * c.height;
    Eigen::Matrix<double, 3, 4> ortho = llff;
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(llff.block<3, 3>(0, 0), Eigen::ComputeFullU | Eigen::ComputeFullV);
    ortho.block<3, 3>(0, 0) = svd.matrixU() * svd.matrixV().transpose();  // re-orthonormalize float data
    c.world_from_camera = OpenCvFromLlff(ortho);
    out.cameras.push_back(c);
    out.near.push_back(near);
    out.far.push_back(far);
  }
  return out;
}

void WritePosesBounds(const std::string& path, const Scene& scene) {
  WSNERF_USER_CHECK(!scene.views.empty(), "poses_bounds writer: scene '", scene.name, "' has no views");
  at::Tensor t = at::zeros({static_cast<int64_t>(scene.views.size()), 17}, at::kDouble);
  double* d = t.data_ptr<double>();
  for (size_t i = 0; i < scene.views.size(); ++i) {
    const Camera& c = scene.views[i].camera;
    WSNERF_USER_CHECK(std::abs(c.fx - c.fy) <= 1e-2 * c.fx, "poses_bounds writer: view '",
                      scene.views[i].name, "' has fx=", c.fx, " != fy=", c.fy,
                      " (LLFF stores one focal length)");
    WSNERF_USER_CHECK(std::abs(c.cx - 0.5 * c.width) <= 1.0 && std::abs(c.cy - 0.5 * c.height) <= 1.0,
                      "poses_bounds writer: view '", scene.views[i].name,
                      "' has an off-centre principal point (LLFF cannot store it)");
    Eigen::Matrix<double, 3, 4> llff = LlffFromOpenCv(c.world_from_camera);
    double* row = d + i * 17;
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 4; ++k) row[r * 5 + k] = llff(r, k);
    }
    row[4] = c.height;
    row[9] = c.width;
    row[14] = c.fx;
    row[15] = scene.near;
    row[16] = scene.far;
  }
  WriteNpy(path, t);
}

// --- transforms.json ------------------------------------------------------------------------
TransformsFile ReadTransformsJson(const std::string& path) {
  Json j = ReadJsonFile(path);
  WSNERF_FILE_CHECK(j.is_object(), path, "top level must be an object");
  auto frames_it = j.find("frames");
  WSNERF_FILE_CHECK(frames_it != j.end() && frames_it->is_array() && !frames_it->empty(), path,
                    "'frames' must be a non-empty array");
  TransformsFile out;
  if (j.contains("llffhold")) {
    WSNERF_FILE_CHECK(j["llffhold"].is_number_integer() && j["llffhold"].get<int64_t>() >= 0 &&
                          j["llffhold"].get<int64_t>() <= 1000000,
                      path, "'llffhold' must be a non-negative integer (at most 1000000)");
    out.llffhold = j["llffhold"].get<int>();
  }
  if (j.contains("wsnerf_near")) out.near = JsonNumber(j, "wsnerf_near", path, "top level");
  if (j.contains("wsnerf_far")) out.far = JsonNumber(j, "wsnerf_far", path, "top level");
  if (j.contains("wsnerf_test_gt")) {
    WSNERF_FILE_CHECK(j["wsnerf_test_gt"].is_boolean(), path, "'wsnerf_test_gt' must be a boolean");
    out.test_gt = j["wsnerf_test_gt"].get<bool>();
  }
  if (j.contains("camera_model")) {
    std::string model = j["camera_model"].is_string() ? j["camera_model"].get<std::string>() : "";
    WSNERF_FILE_CHECK(model == "OPENCV" || model == "PINHOLE" || model == "SIMPLE_PINHOLE", path,
                      "camera_model '", model, "' is not supported (OPENCV, PINHOLE)");
  }
  const auto& frames = *frames_it;
  for (size_t i = 0; i < frames.size(); ++i) {
    const Json& f = frames[i];
    const std::string where = "frames[" + std::to_string(i) + "]";
    WSNERF_FILE_CHECK(f.is_object(), path, where, " must be an object");
    WSNERF_FILE_CHECK(f.contains("file_path") && f["file_path"].is_string(), path, where,
                      ": missing string 'file_path'");
    TransformsFrame frame;
    frame.file_path = f["file_path"].get<std::string>();
    if (frame.file_path.rfind("./", 0) == 0) frame.file_path = frame.file_path.substr(2);
    // Per-frame intrinsics override the global ones.
    auto get = [&](const char* key, double fallback, bool required) {
      if (f.contains(key)) return JsonNumber(f, key, path, where);
      if (j.contains(key)) return JsonNumber(j, key, path, "top level");
      WSNERF_FILE_CHECK(!required, path, where, ": no '", key, "' in the frame or at the top level");
      return fallback;
    };
    Camera c;
    // Sizes are whole positive pixel counts; checked before the cast (a huge double does not fit
    // an int).
    auto size = [&](const char* key) {
      const double v = get(key, 0, true);
      WSNERF_FILE_CHECK(v >= 1 && v <= (1 << 20) && v == std::floor(v), path, where, ": '", key,
                        "' must be a whole number of pixels in [1, 1048576], got ", v);
      return static_cast<int>(v);
    };
    c.width = size("w");
    c.height = size("h");
    double fl_x = get("fl_x", -1, false);
    if (fl_x < 0) {
      double angle = get("camera_angle_x", -1, false);
      WSNERF_FILE_CHECK(angle > 0, path, where, ": needs 'fl_x' or 'camera_angle_x'");
      fl_x = 0.5 * c.width / std::tan(0.5 * angle);
    }
    c.fx = fl_x;
    c.fy = get("fl_y", fl_x, false);
    c.cx = get("cx", 0.5 * c.width, false);
    c.cy = get("cy", 0.5 * c.height, false);
    c.distortion.k1 = get("k1", 0, false);
    c.distortion.k2 = get("k2", 0, false);
    c.distortion.p1 = get("p1", 0, false);
    c.distortion.p2 = get("p2", 0, false);
    c.distortion.k3 = get("k3", 0, false);
    WSNERF_FILE_CHECK(f.contains("transform_matrix") && f["transform_matrix"].is_array() &&
                          (f["transform_matrix"].size() == 4 || f["transform_matrix"].size() == 3),
                      path, where, ": 'transform_matrix' must be a 4x4 (or 3x4) array");
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    const Json& tm = f["transform_matrix"];
    for (size_t r = 0; r < tm.size(); ++r) {
      WSNERF_FILE_CHECK(tm[r].is_array() && tm[r].size() == 4, path, where,
                        ": transform_matrix row ", r, " must have 4 numbers");
      for (int k = 0; k < 4; ++k) {
        WSNERF_FILE_CHECK(tm[r][k].is_number() && std::isfinite(tm[r][k].get<double>()), path, where,
                          ": transform_matrix[", r, "][", k, "] is not a finite number");
        m(r, k) = tm[r][k].get<double>();
      }
    }
    WSNERF_FILE_CHECK(IsRotation(m.block<3, 3>(0, 0), 1e-4), path, where,
                      ": transform_matrix rotation is not orthonormal (scaled poses are not supported)");
    c.world_from_camera = OpenCvFromOpenGl(m);
    try {
      c.Check();
    } catch (const UserError& e) {
      throw FileError(path, where + ": " + e.what());
    }
    frame.camera = c;
    out.frames.push_back(frame);
  }
  return out;
}

void WriteTransformsJson(const std::string& path, const Scene& scene,
                         const std::vector<std::string>& file_paths) {
  WSNERF_USER_CHECK(!scene.views.empty(), "transforms writer: scene '", scene.name, "' has no views");
  WSNERF_USER_CHECK(file_paths.empty() || file_paths.size() == scene.views.size(),
                    "transforms writer: ", file_paths.size(), " file paths for ", scene.views.size(), " views");
  const std::string base = fs::path(path).parent_path().string();
  const Camera& c0 = scene.views.front().camera;
  bool shared = true;
  for (const View& v : scene.views) {
    const Camera& c = v.camera;
    shared &= c.fx == c0.fx && c.fy == c0.fy && c.cx == c0.cx && c.cy == c0.cy &&
              c.width == c0.width && c.height == c0.height && c.distortion.k1 == c0.distortion.k1 &&
              c.distortion.k2 == c0.distortion.k2 && c.distortion.p1 == c0.distortion.p1 &&
              c.distortion.p2 == c0.distortion.p2 && c.distortion.k3 == c0.distortion.k3;
  }
  auto intrinsics = [](Json* j, const Camera& c) {
    (*j)["fl_x"] = c.fx;
    (*j)["fl_y"] = c.fy;
    (*j)["cx"] = c.cx;
    (*j)["cy"] = c.cy;
    (*j)["w"] = c.width;
    (*j)["h"] = c.height;
    (*j)["k1"] = c.distortion.k1;
    (*j)["k2"] = c.distortion.k2;
    (*j)["p1"] = c.distortion.p1;
    (*j)["p2"] = c.distortion.p2;
    if (c.distortion.k3 != 0) (*j)["k3"] = c.distortion.k3;
  };
  Json j;
  j["camera_model"] = "OPENCV";
  if (shared) intrinsics(&j, c0);
  j["llffhold"] = scene.hold;
  j["wsnerf_near"] = scene.near;
  j["wsnerf_far"] = scene.far;
  bool test_gt = true;
  Json frames = Json::array();
  for (size_t i = 0; i < scene.views.size(); ++i) {
    const View& v = scene.views[i];
    Json f;
    std::string fp;
    if (!file_paths.empty()) {
      fp = file_paths[i];
    } else if (!v.image_path.empty()) {
      fp = RelativeTo(scene.ResolvePath(v.image_path), base);
    } else {
      fp = "nv/" + v.name + ".png";
    }
    if (v.image_path.empty()) test_gt = false;
    f["file_path"] = fp;
    f["transform_matrix"] = PoseJson(OpenGlFromOpenCv(v.camera.world_from_camera));
    if (!shared) intrinsics(&f, v.camera);
    frames.push_back(f);
  }
  j["wsnerf_test_gt"] = test_gt;
  j["frames"] = frames;
  WriteJsonFile(path, j);
}

void WriteHoldFile(const std::string& dir, int hold) {
  WSNERF_USER_CHECK(hold >= 0, "hold must be >= 0");
  CreateDirectories(dir);
  for (const auto& entry : fs::directory_iterator(dir)) {
    std::string name = entry.path().filename().string();
    if (name.rfind("hold=", 0) == 0 && name != "hold=" + std::to_string(hold)) fs::remove(entry.path());
  }
  WriteFileAtomic((fs::path(dir) / ("hold=" + std::to_string(hold))).string(), "");
}

void WriteScenePoseFiles(const std::string& dir, const Scene& scene, const SceneWriteOptions& options) {
  options.Check();
  CreateDirectories(dir);
  if (options.poses_bounds) WritePosesBounds((fs::path(dir) / "poses_bounds.npy").string(), scene);
  if (options.transforms_json) WriteTransformsJson((fs::path(dir) / "transforms.json").string(), scene);
  if (options.hold_file) WriteHoldFile(dir, scene.hold);
  if (options.colmap) {
    ColmapModel model;
    std::map<std::string, uint32_t> camera_ids;
    uint32_t next_image = 1;
    for (const View& v : scene.views) {
      ColmapCamera cam = ColmapCameraFromCamera(v.camera, 0);
      std::string key = cam.model + std::to_string(cam.width) + "x" + std::to_string(cam.height);
      for (double p : cam.params) key += "," + std::to_string(p);
      auto it = camera_ids.find(key);
      if (it == camera_ids.end()) {
        uint32_t id = static_cast<uint32_t>(camera_ids.size() + 1);
        it = camera_ids.emplace(key, id).first;
        cam.camera_id = id;
        model.cameras[id] = cam;
      }
      ColmapImage im;
      im.image_id = next_image++;
      im.camera_id = it->second;
      std::string ext = v.image_path.empty() ? ".png" : fs::path(v.image_path).extension().string();
      im.name = v.name + ext;
      ColmapPoseFromCamera(v.camera, &im.camera_from_world_q, &im.camera_from_world_t);
      model.images[im.image_id] = im;
    }
    WriteColmapModel((fs::path(dir) / "sparse" / "0").string(), model, options.colmap_binary);
  }
}

}  // namespace wsnerf
