#pragma once
// The BlurRF-like generator behind `wsnerf generate` (SPEC section 3.2): seeded procedural indoor
// scenes rendered by our CPU ray tracer on an LLFF-like rig of 34 poses, degraded by motion blur,
// defocus, both (SB) or low-light motion blur (real-like), then by the RSBlur realism pipeline.
//
// Output layout under GeneratorOptions::out_dir:
//   OUT/generator.json                  resolved options and preset, list of scenes, timings
// Splits and roles: motion, defocus, sb get preset.test_scenes test + preset.train_scenes train
// scenes; real gets test scenes only (its 2D networks are the motion ones, as DeepDeblurRF uses
// its motion weights on real data).
//   OUT/preview.png                     one row per split: blurry | sharp pairs of a few views
//   OUT/<split>/test/<scene>/           scenes for evaluating radiance fields  (split = motion |
//   OUT/<split>/train/<scene>/          scenes for training the 2D networks     defocus | sb | real)
// Scene names are "scene000", "scene001", ... per split and role. Each scene folder holds:
//   blur/NNN.png        the 29 degraded training views (8-bit, gamma 1/2.2 encoded as RSBlur;
//                       read as sRGB by our readers, see README of datasets)
//   nv/NNN.png          the 5 sharp test views (indices 0, 8, 16, 24, 32), gamma 1/2.2, no noise;
//                       NOT written for real/test scenes (no GT in the evaluated real-like split)
//   OUT/real/sharp/<scene>/NNN.png  the sharp GT of a real/test scene's training views, outside
//                       the evaluated split: only for checking that NIQE ranks sharp above
//                       blurry on the split's own views (CheckNiqeOrdering)
//   images_test/NNN.png sharp GT of the training views (central sub-frame / pinhole render);
//                       not written for real/test scenes
//   hold=8              empty file (BlurRF convention)
//   poses_bounds.npy    exact generator poses, LLFF Nx17, N = 34, sorted view order
//   transforms.json     the same poses (nerfstudio, OpenGL axes) with file paths
//   generator.json      every sampled parameter: seeds, objects, lights, exposure, per-view
//                       trajectory, focus/aperture, ISO, shot/read noise, saturation alpha (no
//                       timings or thread counts: a seed gives byte-identical scene folders)
//   linear/             (only with write_linear_exr) blur_NNN.exr, sharp_NNN.exr, depth_NNN.exr,
//                       sat_NNN.png: linear radiance before the realism pipeline, depth, mask
// NNN is the view index 000..033 in rig order. Read scenes with ReadScene (datasets/scene_io.h).

#include <cstdint>
#include <string>
#include <vector>

#include "core/enum_names.h"
#include "core/json_config.h"

namespace wsnerf {

enum class BlurSplit { kMotion, kDefocus, kSb, kReal };
WSNERF_ENUM_NAMES(BlurSplit, {
    {BlurSplit::kMotion, "motion"}, {BlurSplit::kDefocus, "defocus"}, {BlurSplit::kSb, "sb"},
    {BlurSplit::kReal, "real"}})
std::string BlurSplitName(BlurSplit split);     // "motion" | "defocus" | "sb" | "real"
BlurSplit ParseBlurSplit(const std::string& name);
const std::vector<BlurSplit>& AllBlurSplits();

// Sizes and sample counts of a preset (SPEC 3.2): tiny | quick | paper.
struct GeneratorPreset {
  std::string name;
  int width = 128, height = 96;
  int test_scenes = 1;         // per split
  int train_scenes = 1;        // per split except real (2D-network training scenes)
  int motion_subframes = 15;   // M for motion / SB / real
  int aperture_samples = 16;   // A for defocus / SB
  int pixel_samples = 1;       // primary samples per pixel per sub-frame (stratified jitter)
  int sharp_pixel_samples = 4; // primary samples per pixel of the sharp renders
  int shadow_samples = 2;      // shadow rays per light per shading point
  // Multiplies the motion-blur extent range (1.5-5% of the width; SB 2-5%), for studies over the
  // blur strength (3 gives 6-19 px on a tiny 128-px view). Recorded in generator.json.
  double motion_blur_scale = 1.0;
  // The real-like split is rendered at real_scale x (width, height): it is scored only by
  // no-reference metrics, and the official NIQE model's 96-px blocks must be numerous enough for
  // NIQE to rank the sharp views above the blurry ones. 1 in every preset: on tuning seeds
  // 100-102 (and seeds 0, 1) no affordable scale made the official model order every view
  // (datasets/README), so the main job uses an in-domain model instead; kept for studies.
  int real_scale = 1;
  void Check() const;
  // The preset a split is rendered with: real_scale applied to the real-like split.
  GeneratorPreset ForSplit(BlurSplit split) const;
};
GeneratorPreset GetGeneratorPreset(const std::string& name);  // UserError for unknown names

struct GeneratorOptions {
  std::string preset = "tiny";     // tiny | quick | paper
  std::vector<BlurSplit> splits = {BlurSplit::kMotion, BlurSplit::kDefocus, BlurSplit::kSb,
                                   BlurSplit::kReal};
  uint64_t seed = 0;               // the whole output is a function of (preset, overrides, seed)
  std::string out_dir;             // required
  int threads = 0;                 // renderer threads; 0 = hardware concurrency. Output does not
                                   // depend on it.
  // Overrides of the preset (-1 = keep the preset's value).
  int width = -1, height = -1;
  int test_scenes = -1, train_scenes = -1;
  int motion_subframes = -1, aperture_samples = -1;
  double motion_blur_scale = -1;
  int real_scale = -1;
  int sharp_pixel_samples = -1;
  int num_views = 34;              // rig size (34 = BlurRF); hold is always 8
  bool write_linear_exr = false;   // linear/ sub-products
  bool write_preview = true;       // OUT/preview.png
  bool progress = true;            // progress lines on stdout
  void Check() const;
  GeneratorPreset ResolvedPreset() const;  // the preset with the overrides applied
};

struct GeneratedScene {
  BlurSplit split = BlurSplit::kMotion;
  std::string role;   // "test" | "train"
  std::string name;   // "scene000"
  std::string dir;    // OUT/<split>/<role>/<name>
  double seconds = 0; // wall time to render and write it
};

struct GeneratorResult {
  std::vector<GeneratedScene> scenes;
  std::string preview_path;  // empty when not written
  double seconds = 0;
};

// OUT/real/sharp/<scene> for the real/test scene folder OUT/real/test/<scene>.
std::string RealSharpCheckDir(const std::string& real_test_scene_dir);

// Generates every scene (atomically per file); existing files are overwritten.
GeneratorResult Generate(const GeneratorOptions& options);

// Generates one scene folder; scene_seed picks the scene and all degradation parameters.
// Returns the generator.json record of the scene. Used by Generate() and tests.
Json GenerateOneScene(const std::string& dir, BlurSplit split, bool is_test_scene,
                      uint64_t scene_seed, const GeneratorPreset& preset, int num_views,
                      int threads, bool write_linear_exr);

}  // namespace wsnerf
