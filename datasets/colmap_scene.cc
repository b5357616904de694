#include "datasets/colmap_scene.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/logging.h"
#include "core/sha256.h"
#include "datasets/scene_io.h"

namespace wsnerf {
namespace {

namespace fs = std::filesystem;

// Bumped when what the folder holds or how it is made changes: older folders are not reused.
constexpr const char* kStageVersion = "wsnerf colmap scene v1";

bool HasGivenPoses(const std::string& dir) {
  const fs::path d(dir);
  return fs::exists(d / "poses_bounds.npy") || fs::exists(d / "transforms.json") ||
         fs::exists(d / "sparse" / "0");
}

Scene ReadSource(const std::string& dir) {
  SceneReadOptions read;
  read.require_poses = false;
  return ReadScene(dir, read);
}

// An exclusive flock on path while alive; a file system without locks just runs unlocked (the
// rename below keeps the result correct, at worst COLMAP runs twice).
class FileLock {
 public:
  explicit FileLock(const std::string& path) {
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ >= 0) {
      while (::flock(fd_, LOCK_EX) != 0 && errno == EINTR) {
      }
    }
  }
  ~FileLock() {
    if (fd_ >= 0) ::close(fd_);  // releases the lock
  }
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  int fd_ = -1;
};

std::string JoinNames(const std::vector<std::string>& names, size_t max_listed = 12) {
  std::string out;
  for (size_t i = 0; i < names.size() && i < max_listed; ++i) out += (i ? ", " : "") + names[i];
  if (names.size() > max_listed) out += ", ... (" + std::to_string(names.size() - max_listed) + " more)";
  return out;
}

Json PoseErrorsJson(const PoseErrors& e) {
  return {{"count", e.count}, {"ate_rmse", e.ate_rmse}, {"ate_max", e.ate_max},
          {"rotation_mean_deg", e.rotation_mean_deg}, {"rotation_max_deg", e.rotation_max_deg}};
}

// Outcome of a folder that exists (made now or earlier).
ColmapSceneOutcome FromFolder(const std::string& cache_dir, const std::string& key,
                              ColmapSceneState state) {
  ColmapSceneOutcome o;
  o.key = key;
  o.cache_dir = cache_dir;
  o.record = ReadJsonFile((fs::path(cache_dir) / kPosesRecordFile).string());
  if (o.record.value("status", std::string("ok")) == "failed") {
    o.state = ColmapSceneState::kFailed;
    o.error = o.record.value("error", std::string("colmap failed"));
    if (state == ColmapSceneState::kCached) o.error += " (cached: delete " + cache_dir + " to run colmap again)";
  } else {
    o.state = state;
    o.scene_dir = cache_dir;
  }
  return o;
}

// The folders of one scene's preparation: made under tmp, renamed to final_dir when complete.
struct StagingDirs {
  fs::path root;        // the cache root
  std::string name;     // <scene>-<key12>
  fs::path final_dir;   // root / name
  fs::path tmp;         // the folder while it is made
  fs::path work;        // COLMAP's workspace: not kept
  fs::path colmap_out;  // COLMAP's outputs and log: kept
};

// The folder as it is renamed into place: the log is kept, COLMAP's workspace is not. kMade, or
// kCached when another process won the race (no working lock) and its folder is used.
ColmapSceneState MoveIntoPlace(const StagingDirs& dirs, const Json& record) {
  CreateDirectories(dirs.colmap_out.string());
  std::error_code ec;
  if (fs::exists(dirs.work / "colmap_log.txt"))
    fs::rename(dirs.work / "colmap_log.txt", dirs.colmap_out / "colmap_log.txt", ec);
  fs::remove_all(dirs.work, ec);
  WriteJsonFile((dirs.tmp / kPosesRecordFile).string(), record);  // last
  fs::rename(dirs.tmp, dirs.final_dir, ec);
  if (ec) {
    fs::remove_all(dirs.tmp);
    WSNERF_FILE_CHECK(fs::exists(dirs.final_dir / kPosesRecordFile), dirs.final_dir.string(),
                      "cannot move the colmap folder into place: ", ec.message());
    return ColmapSceneState::kCached;
  }
  return ColmapSceneState::kMade;
}

// Aligns the estimate to the given poses when there are any (recorded in `record`); returns
// given_from_estimate, the identity when there is nothing to align to.
Sim3 AlignToGiven(const Scene& estimate, const Scene& given, bool aligned, Json* record) {
  if (!aligned) {
    (*record)["aligned_to"] = "none";
    (*record)["ate"] = nullptr;
    return Sim3();
  }
  const GtComparison cmp = CompareToGroundTruth(estimate, given);
  (*record)["aligned_to"] = "given";
  (*record)["alignment"] = {{"scale", cmp.gt_from_estimate.scale},
                            {"all", PoseErrorsJson(cmp.all)},
                            {"train", PoseErrorsJson(cmp.train)},
                            {"test", PoseErrorsJson(cmp.test)}};
  (*record)["ate"] = cmp.all.ate_rmse;
  (*record)["rotation_deg"] = cmp.all.rotation_mean_deg;
  return cmp.gt_from_estimate;
}

// The given scene with the estimated poses (in the given poses' frame when aligned), its images
// copied into tmp; the views that keep their given pose are listed in given_pose_views.
Scene EstimatedScene(const ColmapRunResult& result, const Scene& given, bool aligned,
                     const Sim3& frame, const fs::path& tmp, const std::string& scene_name,
                     std::vector<std::string>* given_pose_views) {
  std::map<std::string, const View*> estimated;
  for (const View& v : result.scene.views) estimated[v.name] = &v;
  Scene out;
  out.root = tmp.string();
  out.name = scene_name;
  out.hold = given.hold;
  out.color_space = given.color_space;
  out.scale = given.scale;
  out.near = aligned ? given.near : result.scene.near;
  out.far = aligned ? given.far : result.scene.far;
  auto copy = [&](const std::string& from, const std::string& folder, const std::string& stem) {
    const fs::path src(given.ResolvePath(from));
    const fs::path rel = fs::path(folder) / (stem + src.extension().string());
    CreateDirectories((tmp / folder).string());
    fs::copy_file(src, tmp / rel, fs::copy_options::overwrite_existing);
    return rel.string();
  };
  for (const View& v : given.views) {
    View o = v;
    auto it = estimated.find(v.name);
    if (it != estimated.end()) {
      o.camera = it->second->camera;
      if (aligned) o.camera.world_from_camera = frame.ApplyToPose(o.camera.world_from_camera);
    } else {
      // A test view without an image: nothing to register; its given pose with COLMAP's
      // intrinsics (one camera for the whole capture).
      WSNERF_CHECK(v.image_path.empty(), "colmap scene: view ", v.name,
                   " has an image but no estimate");
      for (const View& e : result.scene.views) {
        if (e.camera.width != v.camera.width || e.camera.height != v.camera.height) continue;
        const Eigen::Matrix4d pose = v.camera.world_from_camera;
        o.camera = e.camera;
        o.camera.world_from_camera = pose;
        break;
      }
      given_pose_views->push_back(v.name);
    }
    if (!v.image_path.empty())
      o.image_path = copy(v.image_path, v.role == ViewRole::kTrain ? "blur" : "nv", v.name);
    if (!v.sharp_path.empty()) o.sharp_path = copy(v.sharp_path, "images_test", v.name);
    out.views.push_back(o);
  }
  out.Check();
  return out;
}

// The pose files of `out` in its root, checked by reading them back.
void WriteSceneFiles(const Scene& out) {
  const fs::path dir(out.root);
  // poses_bounds.npy holds one focal length and a centred principal point per view: written
  // when the estimate fits it (SIMPLE_PINHOLE), else transforms.json alone carries the poses.
  try {
    WritePosesBounds((dir / "poses_bounds.npy").string(), out);
  } catch (const UserError& e) {
    LogInfo("colmap scene: no poses_bounds.npy ({}); transforms.json has the poses", e.what());
  }
  WriteTransformsJson((dir / "transforms.json").string(), out);
  WriteHoldFile(dir.string(), out.hold);
  // What the trainer will read must be this scene, view for view.
  const Scene back = ReadScene(dir.string());
  WSNERF_CHECK(back.views.size() == out.views.size(), "colmap scene ", dir.string(),
               ": reads back ", back.views.size(), " views, wrote ", out.views.size());
  for (size_t i = 0; i < back.views.size(); ++i) {
    WSNERF_CHECK(
        back.views[i].name == out.views[i].name && back.views[i].role == out.views[i].role &&
            back.views[i].image_path.empty() == out.views[i].image_path.empty(),
        "colmap scene ", dir.string(), ": view ", i, " reads back as ", back.views[i].name);
  }
}

// Runs COLMAP on the source scene and moves the finished folder (a scene to train on, or the
// record of views that did not register) into place; throws when COLMAP or the scene fails.
ColmapSceneState MakeSceneFolder(const fs::path& source, const std::string& scene_name,
                                 const std::string& key, const ColmapSceneOptions& options,
                                 const StagingDirs& dirs) {
  ColmapRunOptions run = options.colmap;
  run.workspace = dirs.work.string();
  run.output_dir = dirs.colmap_out.string();
  run.write_outputs = true;
  run.throw_without_model = false;
  LogInfo("colmap poses for {} (content {})", source.string(), key.substr(0, 12));
  ColmapRunResult result = RunColmap(source.string(), run);
  Json record = {{"source", "colmap"},
                 {"key", key},
                 {"cache", key.substr(0, 12)},
                 {"cache_dir", dirs.final_dir.string()},
                 {"scene_source", source.string()},
                 {"colmap_version", result.version.text},
                 {"mode", ColmapPoseModeName(run.mode)},
                 {"camera_model", run.camera_model},
                 {"images", result.image_names.size()},
                 {"registered", result.registered.size()},
                 {"failed", result.failed},
                 {"mapper_attempts", result.mapper_attempts},
                 {"colmap_seconds", result.seconds}};
  if (!result.failed.empty()) {
    const std::string log_final = (dirs.final_dir / "colmap" / "colmap_log.txt").string();
    record["status"] = "failed";
    record["error"] = "colmap: " + std::to_string(result.failed.size()) + " of " +
                      std::to_string(result.image_names.size()) +
                      " views did not register: " + JoinNames(result.failed) + " (" +
                      std::to_string(result.mapper_attempts) + " mapper run(s); log: " + log_final +
                      ")";
    fs::remove_all(dirs.colmap_out);  // a partial model is not a scene to train on
    return MoveIntoPlace(dirs, record);
  }
  const Scene given = ReadSource(source.string());
  const bool aligned = HasGivenPoses(source.string());
  const Sim3 frame = AlignToGiven(result.scene, given, aligned, &record);
  std::vector<std::string> given_pose_views;
  const Scene out =
      EstimatedScene(result, given, aligned, frame, dirs.tmp, scene_name, &given_pose_views);
  WriteSceneFiles(out);
  record["status"] = "ok";
  record["given_pose_views"] = given_pose_views;
  record["near"] = out.near;
  record["far"] = out.far;
  return MoveIntoPlace(dirs, record);
}

// The error of a failed preparation, its COLMAP log kept beside the folder (the staging folder
// is removed).
std::string FailureMessage(const std::exception& e, const StagingDirs& dirs) {
  std::error_code ec;
  std::string log;
  if (fs::exists(dirs.work / "colmap_log.txt")) {
    const fs::path keep = dirs.root / (dirs.name + ".error.log");
    fs::rename(dirs.work / "colmap_log.txt", keep, ec);
    if (!ec) log = keep.string();
  }
  fs::remove_all(dirs.tmp, ec);
  std::string error = e.what();
  if (!log.empty()) {
    // The message names the workspace's log, which is gone: name the kept copy.
    const std::string old_log = (dirs.work / "colmap_log.txt").string();
    const size_t at = error.find(old_log);
    if (at != std::string::npos)
      error.replace(at, old_log.size(), log);
    else
      error += " (log: " + log + ")";
  }
  if (error.rfind("colmap", 0) != 0) error = "colmap: " + error;
  return error;
}

}  // namespace

void ColmapSceneOptions::Check() const {
  colmap.Check();
  WSNERF_USER_CHECK(colmap.mode == ColmapPoseMode::kBlurry && colmap.include_nv,
                    "colmap scene: poses come from the blurry training views and the test views together "
                    "(mode blurry, test views included)");
}

std::string ColmapSceneKey(const std::string& scene_dir, const ColmapSceneOptions& options) {
  options.Check();
  const Scene scene = ReadSource(scene_dir);
  Json views = Json::array();
  for (const View& v : scene.views) {
    views.push_back({{"name", v.name},
                     {"role", ViewRoleName(v.role)},
                     {"image", v.image_path.empty() ? Json(nullptr) : Json(Sha256File(scene.ResolvePath(v.image_path)))},
                     {"sharp", v.sharp_path.empty() ? Json(nullptr) : Json(Sha256File(scene.ResolvePath(v.sharp_path)))}});
  }
  Json pose_files = Json::object();
  for (const char* name : {"poses_bounds.npy", "transforms.json"}) {
    const fs::path p = fs::path(scene_dir) / name;
    if (fs::is_regular_file(p)) pose_files[name] = Sha256File(p.string());
  }
  const fs::path sparse = fs::path(scene_dir) / "sparse" / "0";
  if (fs::is_directory(sparse)) {
    std::vector<std::string> files;
    for (const auto& e : fs::directory_iterator(sparse))
      if (e.is_regular_file()) files.push_back(e.path().filename().string());
    std::sort(files.begin(), files.end());
    for (const std::string& f : files) pose_files["sparse/0/" + f] = Sha256File((sparse / f).string());
  }
  const ColmapRunOptions& c = options.colmap;
  const Json key = {{"stage", kStageVersion},
                    {"views", views},
                    {"pose_files", pose_files},
                    {"colmap", {{"mode", ColmapPoseModeName(c.mode)},
                                {"camera_model", c.camera_model},
                                {"mapper_attempts", c.mapper_attempts},
                                {"max_image_size", c.max_image_size},
                                {"use_gpu", c.use_gpu}}}};
  return Sha256Hex(key.dump());
}

Json ReadPosesRecord(const std::string& scene_dir) {
  const fs::path path = fs::path(scene_dir) / kPosesRecordFile;
  std::error_code ec;
  if (!scene_dir.empty() && fs::is_regular_file(path, ec)) {
    try {
      Json j = ReadJsonFile(path.string());
      if (j.is_object() && j.contains("source")) return j;
    } catch (const std::exception&) {
    }
  }
  return {{"source", "given"}};
}

ColmapSceneOutcome PrepareColmapScene(const std::string& scene_dir, const std::string& cache_root,
                                      const ColmapSceneOptions& options) {
  options.Check();
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  const fs::path source = fs::absolute(scene_dir).lexically_normal();
  std::string scene_name = source.filename().string();
  if (scene_name.empty()) scene_name = source.parent_path().filename().string();

  ColmapSceneOutcome outcome;
  try {
    outcome.key = ColmapSceneKey(source.string(), options);
  } catch (const UserError& e) {
    outcome.state = ColmapSceneState::kFailed;
    outcome.error = std::string("colmap: the scene cannot be read: ") + e.what();
    outcome.seconds = elapsed();
    return outcome;
  }
  const std::string name = scene_name + "-" + outcome.key.substr(0, 12);
  const fs::path root = fs::absolute(cache_root).lexically_normal();
  const fs::path final_dir = root / name;
  outcome.cache_dir = final_dir.string();
  auto cached = [&](ColmapSceneState state) {
    ColmapSceneOutcome o = FromFolder(final_dir.string(), outcome.key, state);
    o.seconds = elapsed();
    return o;
  };
  if (fs::exists(final_dir / kPosesRecordFile)) return cached(ColmapSceneState::kCached);
  if (options.lookup_only) {
    outcome.state = ColmapSceneState::kMissing;
    return outcome;
  }
  DetectColmapVersion(options.colmap.colmap_exe);  // a missing program is the user's to fix: throws
  CreateDirectories((root / ".locks").string());
  FileLock lock((root / ".locks" / (name + ".lock")).string());
  if (fs::exists(final_dir / kPosesRecordFile)) return cached(ColmapSceneState::kCached);  // made while we waited

  const fs::path tmp = root / (".tmp-" + name + "-" + std::to_string(::getpid()));
  const StagingDirs dirs{root, name, final_dir, tmp, tmp / "colmap_work", tmp / "colmap"};
  fs::remove_all(tmp);
  CreateDirectories(tmp.string());
  try {
    return cached(MakeSceneFolder(source, scene_name, outcome.key, options, dirs));
  } catch (const std::exception& e) {
    // colmap exited non-zero, the scene could not be read, ...: not cached, the next run retries.
    outcome.state = ColmapSceneState::kFailed;
    outcome.error = FailureMessage(e, dirs);
    outcome.seconds = elapsed();
    return outcome;
  }
}

}  // namespace wsnerf
