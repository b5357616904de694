#include "datasets/colmap_runner.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <utility>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/logging.h"
#include "core/process.h"
#include "datasets/colmap_model.h"
#include "datasets/scene_io.h"

namespace wsnerf {
namespace {

namespace fs = std::filesystem;

std::string ShellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += "'\\''";
    else out += c;
  }
  return out + "'";
}

// Runs a command line through the shell, returns its exit status and (optionally) stdout+stderr.
int RunShell(const std::string& command, std::string* output) {
  ProcessResult r = RunCommandCapture(command, StderrTo::kOutput);
  if (output) *output = std::move(r.output);
  return r.exit_code;
}

std::string Stem(const std::string& path) { return fs::path(path).stem().string(); }

// The model with the most registered images among workspace/sparse/*.
std::string LargestModel(const std::string& sparse_root) {
  std::string best;
  size_t best_count = 0;
  if (!fs::is_directory(sparse_root)) return best;
  for (const auto& entry : fs::directory_iterator(sparse_root)) {
    if (!entry.is_directory()) continue;
    const std::string dir = entry.path().string();
    if (!fs::exists(entry.path() / "images.bin") && !fs::exists(entry.path() / "images.txt")) continue;
    ColmapModel m = ReadColmapModel(dir);
    if (m.images.size() > best_count) {
      best_count = m.images.size();
      best = dir;
    }
  }
  return best;
}

bool HasPoseFiles(const std::string& dir) {
  return fs::exists(fs::path(dir) / "poses_bounds.npy") || fs::exists(fs::path(dir) / "transforms.json") ||
         fs::exists(fs::path(dir) / "sparse" / "0");
}

}  // namespace

ColmapVersion DetectColmapVersion(const std::string& exe) {
  std::string out;
  int rc = RunShell("QT_QPA_PLATFORM=offscreen " + ShellQuote(exe) + " help", &out);
  std::smatch m;
  static const std::regex kVersion(R"(COLMAP\s+(\d+)\.(\d+)(?:\.(\d+))?)");
  if (rc == 127 || !std::regex_search(out, m, kVersion)) {
    throw UserError("the COLMAP program '" + exe + "' could not be run (exit " + std::to_string(rc) +
                    "); install it (Debian: apt-get install colmap) or pass --colmap PATH");
  }
  ColmapVersion v;
  v.major = std::stoi(m[1]);
  v.minor = std::stoi(m[2]);
  v.patch = m[3].matched ? std::stoi(m[3]) : 0;
  v.text = out.substr(0, out.find('\n'));
  return v;
}

ColmapOptionNames ColmapOptionNamesFor(const ColmapVersion& version) {
  ColmapOptionNames n;
  // COLMAP 3.13 renamed SiftExtraction/SiftMatching options shared by all feature types.
  const bool renamed = version.AtLeast(3, 13);
  n.extraction_use_gpu = renamed ? "FeatureExtraction.use_gpu" : "SiftExtraction.use_gpu";
  n.extraction_num_threads = renamed ? "FeatureExtraction.num_threads" : "SiftExtraction.num_threads";
  n.extraction_max_image_size = renamed ? "FeatureExtraction.max_image_size" : "SiftExtraction.max_image_size";
  n.matching_use_gpu = renamed ? "FeatureMatching.use_gpu" : "SiftMatching.use_gpu";
  n.matching_num_threads = renamed ? "FeatureMatching.num_threads" : "SiftMatching.num_threads";
  n.guided_matching = renamed ? "FeatureMatching.guided_matching" : "SiftMatching.guided_matching";
  return n;
}

ColmapPoseMode ParseColmapPoseMode(const std::string& name) {
  return ParseEnum<ColmapPoseMode>(name, "colmap: --mode");
}

const char* ColmapPoseModeName(ColmapPoseMode mode) {
  return EnumName(mode);
}

void ColmapRunOptions::Check() const {
  WSNERF_USER_CHECK(mode != ColmapPoseMode::kDeblurredPlusNv || !deblurred_dir.empty(),
                    "colmap: --mode deblurred+nv needs --deblurred DIR");
  WSNERF_USER_CHECK(camera_model == "SIMPLE_PINHOLE" || camera_model == "PINHOLE",
                    "colmap: camera model must be SIMPLE_PINHOLE or PINHOLE (got '", camera_model, "')");
  WSNERF_USER_CHECK(!colmap_exe.empty(), "colmap: empty program name");
  WSNERF_USER_CHECK(mapper_attempts >= 1, "colmap: mapper_attempts must be >= 1 (got ", mapper_attempts, ")");
}

namespace {

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The image file of each view to register, by view name. deblurred+nv replaces each training
// view by its deblurred image; the sharp nv/ views go in as they are.
std::map<std::string, std::string> ImagesToRegister(const Scene& scene,
                                                    const ColmapRunOptions& options) {
  std::map<std::string, std::string> sources;
  for (const View& v : scene.views) {
    if (v.role == ViewRole::kTrain) {
      if (options.mode == ColmapPoseMode::kBlurry) {
        sources[v.name] = scene.ResolvePath(v.image_path);
      } else {
        std::string found;
        for (const char* ext : {".png", ".jpg", ".jpeg", ".PNG", ".JPG"}) {
          fs::path p = fs::path(options.deblurred_dir) / (v.name + ext);
          if (fs::exists(p)) {
            found = p.string();
            break;
          }
        }
        WSNERF_FILE_CHECK(!found.empty(), options.deblurred_dir,
                          "no deblurred image for training view '", v.name, "'");
        sources[v.name] = found;
      }
    } else if (!v.image_path.empty() && (options.mode == ColmapPoseMode::kDeblurredPlusNv || options.include_nv)) {
      sources[v.name] = scene.ResolvePath(v.image_path);
    }
  }
  return sources;
}

// A fresh workspace holding the images under their view names: COLMAP's image names are what
// its model is read back by, and a database or model of an earlier run must not leak in.
void PrepareWorkspace(const std::string& work, const std::map<std::string, std::string>& sources,
                      std::vector<std::string>* image_names) {
  fs::remove_all(fs::path(work) / "images");
  fs::remove_all(fs::path(work) / "sparse");
  fs::remove(fs::path(work) / "database.db");
  CreateDirectories(work + "/images");
  CreateDirectories(work + "/sparse");
  for (const auto& [name, src] : sources) {
    fs::copy_file(src, fs::path(work) / "images" / (name + fs::path(src).extension().string()),
                  fs::copy_options::overwrite_existing);
    image_names->push_back(name);
  }
}

// Runs one `colmap <step>` after another, every command line and its output appended to one log
// (so that a failure can be read there after the fact).
struct ColmapSteps {
  std::string exe;  // "QT_QPA_PLATFORM=offscreen 'colmap'"
  std::string log;
  bool quiet = true;

  void Run(const std::string& step, const std::string& args) const {
    std::string cmd = exe + " " + step + " " + args;
    std::string out;
    int rc = RunShell(cmd, &out);
    {
      FILE* f = std::fopen(log.c_str(), "a");
      if (f) {
        std::fprintf(f, "$ %s\n%s\n", cmd.c_str(), out.c_str());
        std::fclose(f);
      }
    }
    if (!quiet) std::fputs(out.c_str(), stdout);
    WSNERF_USER_CHECK(rc == 0, "colmap ", step, " failed (exit ", rc, "); see ", log);
  }
};

std::string FeatureExtractorArgs(const std::string& db, const std::string& images,
                                 const ColmapRunOptions& options, const ColmapOptionNames& names) {
  const std::string gpu = options.use_gpu ? "1" : "0";
  std::string extract = "--database_path " + db + " --image_path " + images +
                        " --ImageReader.single_camera 1 --ImageReader.camera_model " +
                        options.camera_model + " --" + names.extraction_use_gpu + " " + gpu;
  if (options.num_threads > 0) {
    extract += " --" + names.extraction_num_threads + " " + std::to_string(options.num_threads);
  }
  if (options.max_image_size > 0) {
    extract +=
        " --" + names.extraction_max_image_size + " " + std::to_string(options.max_image_size);
  }
  return extract;
}

std::string ExhaustiveMatcherArgs(const std::string& db, const ColmapRunOptions& options,
                                  const ColmapOptionNames& names) {
  const std::string gpu = options.use_gpu ? "1" : "0";
  std::string match = "--database_path " + db + " --" + names.guided_matching + " 1 --" +
                      names.matching_use_gpu + " " + gpu;
  if (options.num_threads > 0) {
    match += " --" + names.matching_num_threads + " " + std::to_string(options.num_threads);
  }
  return match;
}

// Mapper settings of LLFF's imgs2poses (used by DeepDeblurRF), except multiple_models 1: a
// model that stays below COLMAP's min_model_size (min(10, 0.8 N) views) is then dropped and
// the mapper starts again from another initial pair, where with 0 it stops. The seed does not
// change the pair it starts from, and on the noisy real-like split (quick preset) the first pair
// left a model of 2-4 of 29 views in 6 of 7 runs, three seeds alike; with 1, all 5 runs tried
// registered the 29 in one mapper run. When the first model is kept, both settings give the
// same one; of several, the largest is read.
std::string MapperArgs(const std::string& db, const std::string& images,
                       const ColmapRunOptions& options) {
  return "--database_path " + db + " --image_path " + images +
         " --Mapper.min_num_matches 16 --Mapper.tri_min_angle 1.5"
         " --Mapper.init_min_tri_angle 4 --Mapper.multiple_models 1" +
         (options.num_threads > 0 ? " --Mapper.num_threads " + std::to_string(options.num_threads)
                                  : std::string());
}

// The multi-threaded mapper is not deterministic (ColmapRunOptions::mapper_attempts): while views
// stay unregistered it runs again with the next seed. Sets result->sparse_dir to the largest
// model of all attempts ("" when none made one) and result->mapper_attempts.
void MapUntilAllRegister(const ColmapSteps& colmap, const std::string& mapper_args,
                         const std::string& work, size_t num_images, int max_attempts,
                         ColmapRunResult* result) {
  size_t best_count = 0;
  for (int attempt = 0; attempt < max_attempts && best_count < num_images; ++attempt) {
    const std::string output = work + "/sparse/try" + std::to_string(attempt);
    CreateDirectories(output);
    if (attempt == 0) {
      LogInfo("colmap: mapper");
    } else {
      LogInfo("colmap: mapper again (attempt {}, seed {}): {} of {} views registered so far",
              attempt + 1, attempt, best_count, num_images);
    }
    colmap.Run("mapper", mapper_args + " --random_seed " + std::to_string(attempt) +
                             " --output_path " + ShellQuote(output));
    result->mapper_attempts = attempt + 1;
    const std::string largest = LargestModel(output);
    if (largest.empty()) continue;
    const size_t count = ReadColmapModel(largest).images.size();
    if (count > best_count) {
      best_count = count;
      result->sparse_dir = largest;
    }
  }
}

// The scene's views that were given to COLMAP and registered, with the model's cameras and the
// depth range of its points; fills result->registered and result->failed in view order.
Scene EstimatedScene(const Scene& scene, const std::map<std::string, std::string>& sources,
                     const ColmapModel& model, ColmapRunResult* result) {
  std::map<std::string, const ColmapImage*> registered;
  for (const auto& [id, im] : model.images) registered[Stem(im.name)] = &im;

  Scene est;
  est.root = scene.root;
  est.name = scene.name;
  est.hold = scene.hold;
  est.color_space = scene.color_space;
  std::vector<uint32_t> ids;
  for (const View& v : scene.views) {
    if (!sources.count(v.name)) continue;
    auto it = registered.find(v.name);
    if (it == registered.end()) {
      result->failed.push_back(v.name);
      continue;
    }
    View e = v;
    e.camera = ColmapImageCamera(model, *it->second);
    est.views.push_back(e);
    ids.push_back(it->second->image_id);
    result->registered.push_back(v.name);
  }
  std::vector<double> near, far;
  ColmapDepthBounds(model, ids, &near, &far);
  if (!near.empty()) {
    est.near = *std::min_element(near.begin(), near.end());
    est.far = *std::max_element(far.begin(), far.end());
  }
  return est;
}

// sparse/0 always; poses_bounds.npy and transforms.json only when every view registered, as
// those files list every view of the scene. A scene that had poses keeps them: the estimate
// goes to DIR/colmap_<mode>/ unless options.output_dir says where.
void WriteColmapOutputs(const std::string& dir, const ColmapRunOptions& options, bool had_poses,
                        const Scene& scene, const ColmapModel& model, ColmapRunResult* result) {
  const Scene& est = result->scene;
  std::string out = options.output_dir;
  if (out.empty()) {
    const std::string mode = options.mode == ColmapPoseMode::kBlurry ? "blurry" : "deblurred_nv";
    out = had_poses ? (fs::path(dir) / ("colmap_" + mode)).string() : dir;
  }
  result->output_dir = out;
  WriteColmapModel((fs::path(out) / "sparse" / "0").string(), model, true);
  bool all = result->failed.empty() && est.views.size() == scene.views.size();
  if (all) {
    SceneWriteOptions wo;
    wo.hold_file =
        out != dir ? false : !fs::exists(fs::path(dir) / ("hold=" + std::to_string(scene.hold)));
    WriteScenePoseFiles(out, est, wo);
    result->wrote_pose_files = true;
  }
}

}  // namespace

ColmapRunResult RunColmap(const std::string& dir, const ColmapRunOptions& options) {
  options.Check();
  const auto t0 = std::chrono::steady_clock::now();
  ColmapRunResult result;
  result.version = DetectColmapVersion(options.colmap_exe);
  const ColmapOptionNames names = ColmapOptionNamesFor(result.version);

  SceneReadOptions read_options;
  read_options.require_poses = false;
  Scene scene = ReadScene(dir, read_options);
  const bool had_poses = HasPoseFiles(dir);
  const std::map<std::string, std::string> sources = ImagesToRegister(scene, options);
  WSNERF_USER_CHECK(sources.size() >= 3, "colmap: ", dir, " has only ", sources.size(),
                    " images to register");

  const std::string work =
      options.workspace.empty() ? (fs::path(dir) / "colmap_work").string() : options.workspace;
  PrepareWorkspace(work, sources, &result.image_names);
  ColmapSteps colmap;
  colmap.exe = "QT_QPA_PLATFORM=offscreen " + ShellQuote(options.colmap_exe);
  colmap.log = work + "/colmap_log.txt";
  colmap.quiet = options.quiet;
  WriteFileAtomic(colmap.log, "");
  const std::string db = ShellQuote(work + "/database.db");
  const std::string images = ShellQuote(work + "/images");

  LogInfo("colmap {}: feature_extractor on {} images", result.version.text, sources.size());
  colmap.Run("feature_extractor", FeatureExtractorArgs(db, images, options, names));
  LogInfo("colmap: exhaustive_matcher");
  colmap.Run("exhaustive_matcher", ExhaustiveMatcherArgs(db, options, names));
  MapUntilAllRegister(colmap, MapperArgs(db, images, options), work, sources.size(),
                      options.mapper_attempts, &result);
  result.log_path = colmap.log;
  if (result.sparse_dir.empty() && !options.throw_without_model) {
    result.failed = result.image_names;
    result.seconds = SecondsSince(t0);
    return result;
  }
  WSNERF_USER_CHECK(!result.sparse_dir.empty(), "colmap: the mapper produced no model for ", dir,
                    " in ", options.mapper_attempts, " attempts (too few matches?); see ",
                    colmap.log);

  const ColmapModel model = ReadColmapModel(result.sparse_dir);
  result.scene = EstimatedScene(scene, sources, model, &result);
  if (options.write_outputs) WriteColmapOutputs(dir, options, had_poses, scene, model, &result);
  result.seconds = SecondsSince(t0);
  return result;
}

GtComparison CompareToGroundTruth(const Scene& estimate, const Scene& gt,
                                  const Sim3AlignmentOptions& options) {
  std::map<std::string, const View*> gt_by_name;
  for (const View& v : gt.views) gt_by_name[v.name] = &v;
  std::vector<Camera> src, tgt, src_train, tgt_train, src_test, tgt_test;
  GtComparison cmp;
  for (const View& v : estimate.views) {
    auto it = gt_by_name.find(v.name);
    if (it == gt_by_name.end()) continue;
    src.push_back(v.camera);
    tgt.push_back(it->second->camera);
    (it->second->role == ViewRole::kTest ? src_test : src_train).push_back(v.camera);
    (it->second->role == ViewRole::kTest ? tgt_test : tgt_train).push_back(it->second->camera);
    cmp.matched.push_back(v.name);
  }
  WSNERF_USER_CHECK(src.size() >= 3, "colmap --gt: only ", src.size(),
                    " registered views have ground truth; need 3 to align");
  cmp.gt_from_estimate = AlignCameras(src, tgt, options);
  cmp.all = ComputePoseErrors(src, tgt, cmp.gt_from_estimate);
  cmp.train = ComputePoseErrors(src_train, tgt_train, cmp.gt_from_estimate);
  cmp.test = ComputePoseErrors(src_test, tgt_test, cmp.gt_from_estimate);
  return cmp;
}

}  // namespace wsnerf
