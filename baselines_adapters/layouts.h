#pragma once
// Exports a scene (core/scene.h) into the folder layout an external method's loader reads. Every
// image is written as <index>.png, index = the view's position in the scene's sorted order (zero
// padded to at least 3 digits), so that each loader's sorted(os.listdir()) sees our order and
// its hold rule (indices 0, hold, 2*hold, ...) picks our test views. What each layout holds (the
// facts were read in the official loaders; see the <method>.json "loader" lists):
//
//   llff          images_1/ and images/: all views (blurry training views, sharp test views);
//                 poses_bounds.npy: one row per view, [down, right, backwards] | hwf, near, far;
//                 llffhold: the hold value (a file; the configs pass llffhold too).
//   llff_badnerf  images/: the blurry training views only; images_1/: all views;
//                 images_test/: sharp GT of the training views (copies of the blurry views when
//                 the scene has none, as BAD-NeRF's README says); poses_bounds.npy: rows of the
//                 training views only (BAD-NeRF's poses come from COLMAP on images/); llffhold.
//   colmap        images/: all views; sparse/0/{cameras,images,points3D}.bin (PINHOLE, one
//                 camera per distinct intrinsics, OpenCV world-to-camera poses); hold=<k>.
//                 points3D: the scene's own sparse model's points when it has one registered on
//                 the same views, else points sampled in the training frustums (our reading:
//                 COLMAP's SfM points are what the methods start from; see PointsSource).
//   blurrf        blur/: training views, nv/: sharp test views, hold=<k>; also poses_bounds.npy
//                 and transforms.json (DeepDeblurRF ignores them and runs COLMAP itself).
//
// A test view without a ground-truth image (the real split) gets the blurry image of its
// nearest training view in its place (loaders need one file per pose); the manifest marks it.

#include <string>
#include <vector>

#include "baselines_adapters/adapter_spec.h"
#include "core/json_config.h"
#include "core/scene.h"

namespace wsnerf {

struct ExportOptions {
  AdapterLayout layout = AdapterLayout::kLlff;
  // colmap layout without a usable sparse model of the scene: points sampled per training view.
  int frustum_points = 20000;
  uint64_t seed = 0;  // of the sampled points
  void Check() const;
};

struct ExportedView {
  std::string name;     // our view name
  int index = 0;        // position in the scene's sorted order
  int test = -1;        // k-th test view, -1 for training views
  std::string file;     // its image, relative to the export folder (e.g. images_1/008.png)
  bool placeholder = false;  // test view without GT: the nearest training view's image
};

struct ExportManifest {
  std::string layout;
  std::string data_dir;           // absolute
  int hold = 0;
  std::vector<ExportedView> views;  // in scene order
  std::string points_source;      // colmap layout: "scene-model" | "frustum-samples"
  Json ToJson() const;
  static ExportManifest FromJson(const Json& j, const std::string& path);
};

// Writes the layout into data_dir (created; must be empty or absent). Errors name the view and
// what the layout cannot hold (e.g. fx != fy for LLFF, distortion for the 3DGS readers, a BAD-NeRF
// split whose novel-view count does not match its pose initialisation).
ExportManifest ExportSceneLayout(const Scene& scene, const std::string& data_dir,
                                 const ExportOptions& options);

// Width of the exported file numbers for n views (at least 3).
int ExportIndexWidth(int num_views);

}  // namespace wsnerf
