#pragma once
// The radiance-field trainer (SPEC section 5 "Trainer"): patch batches -> rays of the training
// cameras (n virtual cameras per pixel with the BAD-NeRF blur model, K kernel points with
// Deblur-NeRF's deformable sparse kernel) -> one Render call ->
// reconstruction loss (+ the hooks' loss terms) -> Adam with exponentially decayed learning
// rates per parameter group (MLP weights, hash tables, trajectory offsets or the kernel).
// Checkpoints every
// N steps and at the end into <run_dir>/checkpoints/latest.pt (atomic), resumed automatically;
// NaN/Inf in the loss or the parameters stops with TrainingDivergedError and leaves the last
// good checkpoint; a progress line and telemetry.jsonl. Method-specific behaviour plugs in
// through TrainerHooks (trainer_hooks.h).

#include <ATen/ATen.h>

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/scene.h"
#include "engine/blur/blur_formation.h"
#include "engine/blur/camera_trajectory.h"
#include "engine/blur/deformable_kernel.h"
#include "engine/trainer/train_options.h"
#include "engine/trainer/trainer_hooks.h"

namespace torch::optim {
class Adam;
}

namespace wsnerf {

class OccupancyGrid;
class TelemetryWriter;

// Loss or parameters became NaN/Inf. The message names the step and the last good checkpoint.
class TrainingDivergedError : public std::runtime_error {
 public:
  explicit TrainingDivergedError(const std::string& message) : std::runtime_error(message) {}
};

struct TrainSummary {
  int64_t steps = 0;              // completed iterations at the end
  int64_t resumed_from = -1;      // step of the checkpoint resumed from, -1 = fresh start
  double train_seconds = 0;       // training loop time (all sessions of a resumed run)
  double hook_seconds = 0;        // part of train_seconds spent inside the hooks' own code
  int64_t rays_rendered = 0;      // pixels x virtual cameras, all steps
  double rays_per_second = 0;     // rays_rendered / train_seconds
  double rays_per_second_without_hooks = 0;  // rays_rendered / (train_seconds - hook_seconds)
  double first_loss = 0;          // mean loss over the first log window
  double last_loss = 0;           // mean loss over the last log window
  double first_probe_psnr = 0;    // probe PSNR before training (dB), NaN when no probe
  double last_probe_psnr = 0;     // probe PSNR at the end
};

// Paths inside a run directory (SPEC section 2).
std::string CheckpointPath(const std::string& run_dir);
std::string TelemetryPath(const std::string& run_dir);

// Scene box for the contraction from the frusta of all cameras between near and far: centre
// and half extent per axis (margin 5%).
void SceneBoxFromCameras(const Scene& scene, double near, double far,
                         std::array<double, 3>* center, std::array<double, 3>* half_extent);

// Fixes near/far and the contraction box from the scene when options->auto_bounds is set (the
// Trainer does this itself; methods call it first so that their hooks see the final values).
void ResolveAutoBounds(const Scene& scene, TrainerOptions* options);

class Trainer : public TrainerAccess {
 public:
  // `run_dir` empty: nothing is written (benchmarks, unit tests). hooks may be null.
  Trainer(const Scene& scene, const TrainerOptions& options, uint64_t seed, std::string run_dir,
          std::shared_ptr<TrainerHooks> hooks = nullptr);
  ~Trainer() override;

  // Runs until options.iterations (resuming from the run's checkpoint when there is one).
  TrainSummary Train();
  // One iteration; returns the total loss. Exposed for benchmarks and tests.
  double Step();
  // Restores a checkpoint (parameters, optimizer, generators, hook state, targets).
  void Restore(const std::string& checkpoint_path);
  // Writes the checkpoint (after checking the parameters are finite).
  void SaveCheckpointTo(const std::string& path);

  // Full-image renders, sRGB (float, not quantized): test views at their pose; training views
  // as their sharp estimate (middle virtual camera).
  Image RenderViewSrgb(int view);
  // Probe PSNR now (dB) against the probe's GT.
  double ProbePsnr();

  const TrainingCameras& cameras() const { return cameras_; }
  // Deblur-NeRF's deformable sparse kernel (null unless trainer.blur_kernel is "dsk").
  const DeformableKernel* kernel() const { return kernel_.get(); }
  // Whether step `step` renders through the kernel (it starts after kernel.start_fraction).
  bool KernelActiveAt(int64_t step) const;
  // Index in train_views() of a scene view, -1 when it is not a training view.
  int SlotOfView(int view) const;
  // The last recorded value of every telemetry scalar.
  const Json& last_telemetry() const { return last_telemetry_; }
  int64_t rays_rendered() const { return rays_rendered_; }
  double last_samples_per_ray() const { return last_samples_per_ray_; }
  double last_marched_per_ray() const { return last_marched_per_ray_; }
  double train_seconds() const { return train_seconds_; }
  double hook_seconds() const { return hook_seconds_; }

  // TrainerAccess
  const Scene& scene() const override { return scene_; }
  const std::vector<int>& train_views() const override { return train_views_; }
  int64_t step() const override { return step_; }
  int64_t total_steps() const override { return options_.iterations; }
  uint64_t seed() const override { return seed_; }
  const std::string& run_dir() const override { return run_dir_; }
  RadianceField& field() override { return *field_; }
  const TrainerOptions& options() const override { return options_; }
  const CameraTrajectories* trajectories() const override { return trajectories_.get(); }
  void ResetField(int generation) override;
  Image RenderTrainCrop(int slot, int x0 = 0, int y0 = 0, int w = 0, int h = 0) override;
  Image RenderViewCrop(int view, int x0 = 0, int y0 = 0, int w = 0, int h = 0) override;
  const at::Tensor& TrainingTarget(int slot) const override;
  const at::Tensor& BlurryImage(int slot) const override { return blurry_.at(slot); }
  void SetTrainingTarget(int slot, const at::Tensor& srgb) override;

 private:
  void SetLearningRates();
  void CheckParametersFinite(const char* when);
  [[noreturn]] void Diverged(const std::string& what);
  RenderOptions EvalRenderOptions() const;
  Image RenderPixels(const Rays& rays, int w, int h);
  void WriteTelemetry(double loss, const std::map<std::string, double>& terms, bool force);
  // One event line {"step", "event": name, scalars...} (a hook schedule's output).
  void WriteEvent(const std::string& name, const std::map<std::string, double>& scalars);

  Scene scene_;
  TrainerOptions options_;
  uint64_t seed_;
  std::string run_dir_;
  std::shared_ptr<TrainerHooks> hooks_;
  std::vector<int> train_views_;
  std::vector<at::Tensor> blurry_;     // observations per slot (sRGB)
  std::vector<bool> target_replaced_;  // slot target differs from the initial one (checkpointed)
  TrainingCameras cameras_;
  std::unique_ptr<PatchSampler> sampler_;
  std::shared_ptr<RadianceField> field_;
  std::unique_ptr<OccupancyGrid> occupancy_;
  std::unique_ptr<CameraTrajectories> trajectories_;
  std::shared_ptr<DeformableKernel> kernel_;
  int pose_group_ = -1;    // optimizer group of the trajectory offsets, -1 = none
  int kernel_group_ = -1;  // optimizer group of the kernel, -1 = none
  std::unique_ptr<torch::optim::Adam> optimizer_;
  std::unique_ptr<TelemetryWriter> telemetry_;
  int probe_view_ = -1;   // scene view index with GT, or -1: slot 0 vs its target
  at::Tensor probe_gt_;   // sRGB HxWx3
  PruneSchedule prune_schedule_;
  int64_t step_ = 0;
  int64_t rays_rendered_ = 0;
  double train_seconds_ = 0;
  double hook_seconds_ = 0;  // inside the hooks (ExtraLoss forward, schedules, start/finish)
  double last_step_rays_per_s_ = 0;
  double last_samples_per_ray_ = 0;   // with gradients, after pruning
  double last_marched_per_ray_ = 0;   // before pruning (density-only pass)
  double last_probe_psnr_ = 0;
  int64_t last_good_checkpoint_step_ = -1;
  std::map<std::string, double> window_sum_;
  int64_t window_count_ = 0;
  Json last_telemetry_ = Json::object();
};

}  // namespace wsnerf
