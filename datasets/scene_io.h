#pragma once
// Reading and writing scenes in the layouts the field uses (SPEC section 3.1). One entry point,
// ReadScene(), detects the layout of a folder and returns a validated wsnerf::Scene whose views
// are in sorted file order with train/test roles given by the hold rule.
//
// Layouts recognised by ReadScene (first match wins in kAuto):
//   BlurRF      DIR/blur/*.png (blurry training views), DIR/nv/*.png (sharp test views), an empty
//               file DIR/hold=<k>. Poses from DIR/poses_bounds.npy, else DIR/transforms.json, else
//               DIR/sparse/0 (rows/frames/images in sorted name order over blur/ and nv/ together).
//   LLFF        DIR/poses_bounds.npy (Nx17) with images in DIR/images_<factor>/ (or DIR/images/):
//               the Deblur-NeRF layout; indices 0, hold, 2*hold ... are the sharp test views.
//   transforms  DIR/transforms.json (nerfstudio; OpenGL camera axes; per-frame or global
//               intrinsics); frame file_path relative to DIR.
//   COLMAP      DIR/sparse/0/{cameras,images,points3D}.{bin,txt} with images in DIR/images/.
// In every layout DIR/images_test/<stem>.* (BAD-NeRF) gives View::sharp_path of training views.
// The hold value comes from options.hold, else a DIR/hold=<k> file, else DIR/llffhold (a file
// holding a number), else transforms.json "llffhold", else 8.
//
// A test view without a ground-truth image (the real-like split of `wsnerf generate`, whose
// transforms.json says "wsnerf_test_gt": false) has an empty View::image_path.

#include <string>
#include <vector>

#include "core/enum_names.h"
#include "core/scene.h"

namespace wsnerf {

enum class SceneFormat { kAuto, kBlurRf, kLlff, kTransformsJson, kColmap };
WSNERF_ENUM_NAMES(SceneFormat, {
    {SceneFormat::kAuto, "auto"}, {SceneFormat::kBlurRf, "blurrf"}, {SceneFormat::kLlff, "llff"},
    {SceneFormat::kTransformsJson, "transforms"}, {SceneFormat::kColmap, "colmap"}})
std::string SceneFormatName(SceneFormat format);  // "auto" | "blurrf" | "llff" | "transforms" | "colmap"
SceneFormat ParseSceneFormat(const std::string& name);  // UserError on anything else

// Where a BlurRF/LLFF scene's poses come from.
enum class PoseSource { kAuto, kPosesBounds, kTransformsJson, kColmap };
WSNERF_ENUM_NAMES(PoseSource, {
    {PoseSource::kAuto, "auto"}, {PoseSource::kPosesBounds, "poses_bounds"},
    {PoseSource::kTransformsJson, "transforms"}, {PoseSource::kColmap, "colmap"}})
std::string PoseSourceName(PoseSource source);
PoseSource ParsePoseSource(const std::string& name);

struct SceneReadOptions {
  // Layout to read; kAuto detects it (order: BlurRF, LLFF, transforms, COLMAP).
  SceneFormat format = SceneFormat::kAuto;
  // For BlurRF/LLFF: which pose file to use; kAuto = poses_bounds.npy, transforms.json, sparse/0.
  PoseSource pose_source = PoseSource::kAuto;
  // LLFF image folder images_<factor>/; 0 = images_1/ if present else images/.
  int factor = 0;
  // Hold value; -1 = from the folder (see above), 0 = no test views.
  int hold = -1;
  // Check that every image file exists (and that its size matches the camera when
  // check_image_sizes is set: reads the file headers, slower).
  bool check_images = true;
  bool check_image_sizes = false;
  // When false a BlurRF folder without any pose file is accepted: cameras get identity poses
  // and a default focal length of 1.2*max(w,h) (used by `wsnerf colmap` before poses exist).
  bool require_poses = true;
  void Check() const;
};

// Reads and validates a scene folder. Errors (FileError) name the file and the field.
Scene ReadScene(const std::string& dir, const SceneReadOptions& options = {});
// The layout ReadScene would use for dir (kAuto never returned); FileError when none matches.
SceneFormat DetectSceneFormat(const std::string& dir);

// --- Pose files ---------------------------------------------------------------------------------
// One camera per row of poses_bounds.npy in row order plus per-row bounds.
struct PosesBoundsFile {
  std::vector<Camera> cameras;  // fx = fy = focal, cx = w/2, cy = h/2, no distortion
  std::vector<double> near, far;
};
// Validates shape Nx17, finite values, rotations, positive h/w/f and near < far.
PosesBoundsFile ReadPosesBounds(const std::string& path);
// Rows in view order; per-view bounds = the scene's near/far. Cameras must have fx == fy
// (within 1e-6 relative) and a centred principal point (LLFF cannot store anything else): else
// UserError. Atomic.
void WritePosesBounds(const std::string& path, const Scene& scene);

// nerfstudio transforms.json. Frames carry file_path relative to the json's folder.
struct TransformsFrame {
  std::string file_path;
  Camera camera;
};
struct TransformsFile {
  std::vector<TransformsFrame> frames;  // in file order
  int llffhold = -1;                    // -1 when absent
  double near = -1, far = -1;           // "wsnerf_near"/"wsnerf_far" extras, -1 when absent
  bool test_gt = true;                  // "wsnerf_test_gt" extra (false: test images absent)
};
TransformsFile ReadTransformsJson(const std::string& path);
// file_paths: one per view, relative to the json's folder (default: the views' image_path, or
// for test views without an image, "nv/<name>.png"). Writes camera_model OPENCV, global
// intrinsics when all views share them, else per-frame ones; OpenGL axes.
void WriteTransformsJson(const std::string& path, const Scene& scene,
                         const std::vector<std::string>& file_paths = {});

// Writes DIR/hold=<k> (an empty file).
void WriteHoldFile(const std::string& dir, int hold);

// --- Whole-scene writers --------------------------------------------------------------------------
struct SceneWriteOptions {
  // Layout of the pose files written beside the images (images are not copied).
  bool poses_bounds = true;     // DIR/poses_bounds.npy
  bool transforms_json = true;  // DIR/transforms.json
  bool colmap = false;          // DIR/sparse/0 (no 3D points)
  bool colmap_binary = true;    // .bin, else .txt
  bool hold_file = true;        // DIR/hold=<k>
  void Check() const {}
};
// Writes the pose files of `scene` into dir; image paths in them are made relative to dir.
void WriteScenePoseFiles(const std::string& dir, const Scene& scene,
                         const SceneWriteOptions& options = {});

// Sorted stems+paths of the image files (png, jpg, jpeg, exr, bmp, tif, tiff) in a folder.
struct ImageFileEntry {
  std::string stem;
  std::string path;
};
std::vector<ImageFileEntry> ListImageFiles(const std::string& dir);

}  // namespace wsnerf
