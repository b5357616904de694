#include "datasets/colmap_runner.h"

#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <regex>
#include <set>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/logging.h"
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
  std::string full = command + " 2>&1";
  FILE* pipe = ::popen(full.c_str(), "r");
  if (pipe == nullptr) return -1;
  std::array<char, 4096> buf;
  std::string out;
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) out.append(buf.data(), n);
  int status = ::pclose(pipe);
  if (output) *output = out;
  if (status == -1) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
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

void ColmapRunOptions::Check() const {
  WSNERF_USER_CHECK(mode == "blurry" || mode == "deblurred+nv", "colmap: --mode must be blurry or deblurred+nv (got '",
                    mode, "')");
  WSNERF_USER_CHECK(mode != "deblurred+nv" || !deblurred_dir.empty(),
                    "colmap: --mode deblurred+nv needs --deblurred DIR");
  WSNERF_USER_CHECK(camera_model == "SIMPLE_PINHOLE" || camera_model == "PINHOLE",
                    "colmap: camera model must be SIMPLE_PINHOLE or PINHOLE (got '", camera_model, "')");
  WSNERF_USER_CHECK(!colmap_exe.empty(), "colmap: empty program name");
  WSNERF_USER_CHECK(mapper_attempts >= 1, "colmap: mapper_attempts must be >= 1 (got ", mapper_attempts, ")");
}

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

  // Images to register, by view name.
  std::map<std::string, std::string> sources;
  for (const View& v : scene.views) {
    if (v.role == ViewRole::kTrain) {
      if (options.mode == "blurry") {
        sources[v.name] = scene.ResolvePath(v.image_path);
      } else {
        std::string found;
        for (const char* ext : {".png", ".jpg", ".jpeg", ".PNG", ".JPG"}) {
          fs::path p = fs::path(options.deblurred_dir) / (v.name + ext);
          if (fs::exists(p)) { found = p.string(); break; }
        }
        WSNERF_FILE_CHECK(!found.empty(), options.deblurred_dir, "no deblurred image for training view '",
                          v.name, "'");
        sources[v.name] = found;
      }
    } else if (!v.image_path.empty() && (options.mode == "deblurred+nv" || options.include_nv)) {
      sources[v.name] = scene.ResolvePath(v.image_path);
    }
  }
  WSNERF_USER_CHECK(sources.size() >= 3, "colmap: ", dir, " has only ", sources.size(), " images to register");

  const std::string work = options.workspace.empty() ? (fs::path(dir) / "colmap_work").string() : options.workspace;
  fs::remove_all(fs::path(work) / "images");
  fs::remove_all(fs::path(work) / "sparse");
  fs::remove(fs::path(work) / "database.db");
  CreateDirectories(work + "/images");
  CreateDirectories(work + "/sparse");
  for (const auto& [name, src] : sources) {
    fs::copy_file(src, fs::path(work) / "images" / (name + fs::path(src).extension().string()),
                  fs::copy_options::overwrite_existing);
    result.image_names.push_back(name);
  }
  const std::string log = work + "/colmap_log.txt";
  WriteFileAtomic(log, "");
  const std::string exe = "QT_QPA_PLATFORM=offscreen " + ShellQuote(options.colmap_exe);
  const std::string db = ShellQuote(work + "/database.db");
  const std::string images = ShellQuote(work + "/images");
  auto run = [&](const std::string& step, const std::string& args) {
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
    if (!options.quiet) std::fputs(out.c_str(), stdout);
    WSNERF_USER_CHECK(rc == 0, "colmap ", step, " failed (exit ", rc, "); see ", log);
  };
  const std::string gpu = options.use_gpu ? "1" : "0";
  std::string extract = "--database_path " + db + " --image_path " + images +
                        " --ImageReader.single_camera 1 --ImageReader.camera_model " + options.camera_model +
                        " --" + names.extraction_use_gpu + " " + gpu;
  if (options.num_threads > 0) extract += " --" + names.extraction_num_threads + " " + std::to_string(options.num_threads);
  if (options.max_image_size > 0) extract += " --" + names.extraction_max_image_size + " " + std::to_string(options.max_image_size);
  LogInfo("colmap {}: feature_extractor on {} images", result.version.text, sources.size());
  run("feature_extractor", extract);
  std::string match = "--database_path " + db + " --" + names.guided_matching + " 1 --" + names.matching_use_gpu + " " + gpu;
  if (options.num_threads > 0) match += " --" + names.matching_num_threads + " " + std::to_string(options.num_threads);
  LogInfo("colmap: exhaustive_matcher");
  run("exhaustive_matcher", match);
  // Mapper settings of LLFF's imgs2poses (used by DeepDeblurRF), except multiple_models 1: a
  // model that stays below COLMAP's min_model_size (min(10, 0.8 N) views) is then dropped and
  // the mapper starts again from another initial pair, where with 0 it stops. The seed does not
  // change the pair it starts from, and on the noisy real-like split (quick preset) the first pair
  // left a model of 2-4 of 29 views in 6 of 7 runs, three seeds alike; with 1, all 5 runs tried
  // registered the 29 in one mapper run. When the first model is kept, both settings give the
  // same one; of several, the largest is read.
  const std::string mapper = "--database_path " + db + " --image_path " + images +
                             " --Mapper.min_num_matches 16 --Mapper.tri_min_angle 1.5"
                             " --Mapper.init_min_tri_angle 4 --Mapper.multiple_models 1" +
                             (options.num_threads > 0 ? " --Mapper.num_threads " + std::to_string(options.num_threads)
                                                      : std::string());
  size_t best_count = 0;
  for (int attempt = 0; attempt < options.mapper_attempts && best_count < sources.size(); ++attempt) {
    const std::string output = work + "/sparse/try" + std::to_string(attempt);
    CreateDirectories(output);
    if (attempt == 0) {
      LogInfo("colmap: mapper");
    } else {
      LogInfo("colmap: mapper again (attempt {}, seed {}): {} of {} views registered so far", attempt + 1, attempt,
              best_count, sources.size());
    }
    run("mapper", mapper + " --random_seed " + std::to_string(attempt) + " --output_path " + ShellQuote(output));
    result.mapper_attempts = attempt + 1;
    const std::string largest = LargestModel(output);
    if (largest.empty()) continue;
    const size_t count = ReadColmapModel(largest).images.size();
    if (count > best_count) {
      best_count = count;
      result.sparse_dir = largest;
    }
  }
  result.log_path = log;
  if (result.sparse_dir.empty() && !options.throw_without_model) {
    result.failed = result.image_names;
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return result;
  }
  WSNERF_USER_CHECK(!result.sparse_dir.empty(), "colmap: the mapper produced no model for ", dir,
                    " in ", options.mapper_attempts, " attempts (too few matches?); see ", log);
  ColmapModel model = ReadColmapModel(result.sparse_dir);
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
      result.failed.push_back(v.name);
      continue;
    }
    View e = v;
    e.camera = ColmapImageCamera(model, *it->second);
    est.views.push_back(e);
    ids.push_back(it->second->image_id);
    result.registered.push_back(v.name);
  }
  std::vector<double> near, far;
  ColmapDepthBounds(model, ids, &near, &far);
  if (!near.empty()) {
    est.near = *std::min_element(near.begin(), near.end());
    est.far = *std::max_element(far.begin(), far.end());
  }
  result.scene = est;

  if (options.write_outputs) {
    std::string out = options.output_dir;
    if (out.empty()) {
      out = had_poses ? (fs::path(dir) / ("colmap_" + std::string(options.mode == "blurry" ? "blurry" : "deblurred_nv"))).string()
                      : dir;
    }
    result.output_dir = out;
    WriteColmapModel((fs::path(out) / "sparse" / "0").string(), model, true);
    // LLFF and transforms files list every view of the scene: only when all registered.
    bool all = result.failed.empty() && est.views.size() == scene.views.size();
    if (all) {
      SceneWriteOptions wo;
      wo.hold_file = out != dir ? false : !fs::exists(fs::path(dir) / ("hold=" + std::to_string(scene.hold)));
      WriteScenePoseFiles(out, est, wo);
      result.wrote_pose_files = true;
    }
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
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
