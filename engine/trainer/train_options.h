#pragma once
// TrainerOptions: everything that determines a training run of the radiance-field engine, with
// JSON round trip (config.json of a run directory and the presets). The JSON form is complete:
// every field is written, so the config hash covers the whole resolved configuration.

#include <cstdint>
#include <string>

#include "core/enum_names.h"
#include "core/json_config.h"
#include "engine/blur/camera_trajectory.h"
#include "engine/blur/deformable_kernel.h"
#include "engine/field/field.h"
#include "engine/field/occupancy_grid.h"
#include "engine/field/patch_sampler.h"
#include "engine/field/renderer.h"

namespace wsnerf {

// What the reconstruction loss compares with: "blurry" (the observations) or "sharp" (the sharp
// GT of the training views, images_test/: the sharp-oracle upper bound).
enum class TrainingImages { kBlurry, kSharp };
WSNERF_ENUM_NAMES(TrainingImages, {
    {TrainingImages::kBlurry, "blurry"}, {TrainingImages::kSharp, "sharp"}})
// UserError naming `context` for anything but "blurry" or "sharp".
TrainingImages ParseTrainingImages(const std::string& name, const std::string& context);
const char* TrainingImagesName(TrainingImages images);

struct TrainerOptions {
  // Optimizer steps.
  int64_t iterations = 2000;
  // Rays per step as patches.
  PatchSamplerOptions sampler;
  // The radiance field. Its `precision` ("auto" | "bf16" | "fp32", mixed_precision.h) is the
  // top-level JSON key "precision" (`--set trainer.precision=fp32`): a property of the whole run.
  FieldOptions field;
  // Sampling along rays. near/far are taken from the scene when auto_bounds is true.
  RenderOptions render;
  OccupancyGridOptions occupancy;
  // Use the occupancy grid for empty-space skipping.
  bool use_occupancy = true;
  // near/far from the scene bounds, the contraction box from the training camera frusta.
  bool auto_bounds = true;
  // Samples per ray when rendering test views (0 = same as training).
  int eval_samples_per_ray = 0;
  // What the reconstruction loss compares with (JSON "training_images").
  TrainingImages training_images = TrainingImages::kBlurry;
  // BAD-NeRF blur formation (virtual cameras along a learned exposure trajectory).
  bool blur_model = false;
  TrajectoryOptions trajectory;
  // Deblur-NeRF blur formation (JSON "blur_kernel": "none" | "dsk"): K rays per pixel from a
  // learned deformable sparse kernel, weighted in linear radiance (deformable_kernel.h). Excludes
  // blur_model.
  BlurKernel blur_kernel = BlurKernel::kNone;
  DeformableKernelOptions kernel;
  // Learning rates, decayed exponentially from *_init to *_final over the iterations.
  double lr_mlp_init = 5e-4;
  double lr_mlp_final = 5e-5;
  // Hash tables (instant-ngp uses 1e-2; recorded in results).
  double lr_grid_init = 1e-2;
  double lr_grid_final = 1e-3;
  // Trajectory offsets (BAD-NeRF: same rate as the field).
  double lr_pose_init = 5e-4;
  double lr_pose_final = 5e-5;
  // Deformable kernel (MLP, view embeddings, canonical points; the official code: the field's
  // rate).
  double lr_kernel_init = 5e-4;
  double lr_kernel_final = 5e-5;
  // Adam.
  double adam_beta1 = 0.9;
  double adam_beta2 = 0.99;
  double adam_eps = 1e-15;
  // Weight of the trajectory regularizer mean(|offset_k - offset_mid|^2) (0 = off; SPEC gamma).
  double trajectory_reg_weight = 0.0;
  // Checkpoint every N steps (0 = only at the end).
  int64_t checkpoint_every = 500;
  // Telemetry line every N steps.
  int64_t log_every = 25;
  // Probe PSNR (first test view with GT, else the first training slot) every N steps (0 = off).
  int64_t probe_every = 250;
  // Check parameters for NaN/Inf every N steps (and always before a checkpoint).
  int64_t param_check_every = 10;
  // Progress line at most every this many seconds when stdout is not a terminal.
  double progress_interval_s = 5.0;
  // "cpu" or "cuda" (a CUDA build of libtorch).
  std::string device = "cpu";

  void Check() const;
  // Rays rendered per pixel: virtual cameras (blur_model), kernel points (blur_kernel) or 1.
  int RaysPerPixel() const;
};

Json TrainerOptionsToJson(const TrainerOptions& options);
// Reads every key of `json` over `options` (missing keys keep their value); unknown keys and
// wrong types throw UserError naming `context` and the key.
void ReadTrainerOptions(const Json& json, const std::string& context, TrainerOptions* options);
// The trainer block of a run's config read over the defaults and range-checked (Check()); every
// error, a range error included, starts with `file` so that the user knows which config it was.
TrainerOptions ReadCheckedTrainerOptions(const Json& trainer, const std::string& file);

// Exponential decay lr(t) = init * (final / init)^(t / total), t clamped to [0, total].
double ExponentialDecay(double init, double final_value, int64_t step, int64_t total);

}  // namespace wsnerf
