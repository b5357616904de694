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

}  // namespace wsnerf
