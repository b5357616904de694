#pragma once
// Runs the `colmap` program (SPEC section 3.3): feature_extractor (single camera, CPU SIFT),
// exhaustive_matcher (guided matching), mapper; reads the model and writes sparse/0,
// poses_bounds.npy and transforms.json into the scene folder. The GPU option names changed in
// COLMAP 3.13 (SiftExtraction.use_gpu -> FeatureExtraction.use_gpu, SiftMatching.use_gpu ->
// FeatureMatching.use_gpu, SiftMatching.guided_matching -> FeatureMatching.guided_matching);
// the version is detected and the right names are passed.

#include <string>
#include <vector>

#include "core/enum_names.h"
#include "core/scene.h"
#include "datasets/sim3_alignment.h"

namespace wsnerf {

struct ColmapVersion {
  int major = 0, minor = 0, patch = 0;
  std::string text;  // first line of `colmap help`
  bool AtLeast(int maj, int min) const { return major > maj || (major == maj && minor >= min); }
};
// Runs `<exe> help`; UserError (exit 2) when the program cannot be run.
ColmapVersion DetectColmapVersion(const std::string& exe);

// Option names for the detected version.
struct ColmapOptionNames {
  std::string extraction_use_gpu, extraction_num_threads, extraction_max_image_size;
  std::string matching_use_gpu, matching_num_threads, guided_matching;
};
ColmapOptionNames ColmapOptionNamesFor(const ColmapVersion& version);

// Which images COLMAP registers.
enum class ColmapPoseMode {
  // "blurry": the blurry training views blur/ (Deblur-NeRF real) plus nv/ when include_nv.
  kBlurry,
  // "deblurred+nv": deblurred_dir (one image per training view, same stems) plus the sharp test
  // views nv/ (DeepDeblurRF).
  kDeblurredPlusNv,
};
WSNERF_ENUM_NAMES(ColmapPoseMode, {
    {ColmapPoseMode::kBlurry, "blurry"}, {ColmapPoseMode::kDeblurredPlusNv, "deblurred+nv"}})
// UserError for anything but "blurry" or "deblurred+nv".
ColmapPoseMode ParseColmapPoseMode(const std::string& name);
const char* ColmapPoseModeName(ColmapPoseMode mode);

struct ColmapRunOptions {
  std::string colmap_exe = "colmap";  // program name or path
  ColmapPoseMode mode = ColmapPoseMode::kBlurry;
  std::string deblurred_dir;          // for mode deblurred+nv
  bool include_nv = true;             // mode blurry: also register the nv/ views
  std::string camera_model = "SIMPLE_PINHOLE";  // or "PINHOLE"
  bool use_gpu = false;
  int num_threads = -1;               // -1 = colmap default
  int max_image_size = 0;             // 0 = colmap default
  // COLMAP's multi-threaded mapper is not deterministic: the same images sometimes give a model
  // of 3 views instead of 34 (seen in CI). While views stay unregistered the mapper runs again
  // with the next --random_seed, up to this many times, and the largest model is kept. (It runs
  // with --Mapper.multiple_models 1, so that a model that stays small is dropped and the mapper
  // starts again from another initial pair: see colmap_runner.cc.)
  int mapper_attempts = 3;
  std::string workspace;              // default DIR/colmap_work
  // Where sparse/0, poses_bounds.npy and transforms.json go. Empty: the scene folder when it has
  // no pose file yet, else DIR/colmap_<mode>/ (so that a generated scene's exact poses are
  // never overwritten by estimates).
  std::string output_dir;
  bool write_outputs = true;
  bool quiet = true;                  // colmap's own output goes to workspace/colmap_log.txt
  // When the mapper makes no model at all (too few matches): true = UserError; false = a result
  // whose every image is in `failed` (no outputs written), as for views that do not register.
  bool throw_without_model = true;
  void Check() const;
};

struct ColmapRunResult {
  ColmapVersion version;
  std::vector<std::string> image_names;      // all images given to colmap (sorted)
  std::vector<std::string> registered;       // names that registered
  std::vector<std::string> failed;           // names that did not
  Scene scene;                               // registered views only, estimated poses
  std::string sparse_dir;                    // model that was read
  int mapper_attempts = 0;                   // mapper runs it took (see ColmapRunOptions)
  std::string output_dir;                    // where the outputs went (empty: not written)
  bool wrote_pose_files = false;             // poses_bounds/transforms need every view registered
  double seconds = 0;
  std::string log_path;                      // colmap's output (workspace/colmap_log.txt)
};
// dir is a BlurRF or LLFF scene folder. UserError if colmap is missing or no model results.
ColmapRunResult RunColmap(const std::string& dir, const ColmapRunOptions& options);

// Aligns the estimated views to gt views by name (views missing from either side skipped).
struct GtComparison {
  Sim3 gt_from_estimate;
  PoseErrors all, train, test;  // over matched views, blurry training ones, sharp test ones
  std::vector<std::string> matched;
};
GtComparison CompareToGroundTruth(const Scene& estimate, const Scene& gt,
                                  const Sim3AlignmentOptions& options = {});

}  // namespace wsnerf
