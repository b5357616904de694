#pragma once
// Extension points of the trainer (SPEC section 6). A method that needs more than the
// reconstruction loss (WS-NeRF's guide loss and controller, DeepDeblurRF's alternation) is a
// TrainerHooks subclass; the trainer core never changes for it. The hooks see:
//   * every rendered patch batch, sharp and blurry, with the patch pixel coordinates and the
//     training slots (ExtraLoss: return loss terms; they are added to the loss and logged);
//   * named periodic callbacks (Schedules(): e.g. the WS-NeRF control step and the 2D executor
//     refresh of D_j, each with its own period) with access to renders of chosen views and crops,
//     the training targets, the trajectories and a reset of the field (DeepDeblurRF restarts);
//     a callback neither forces a telemetry line nor resets the loss window: the scalars it
//     returns are written as an event line {"step", "event": name, ...};
//   * telemetry: their own scalars, merged into telemetry.jsonl lines;
//   * timing: the trainer measures the time spent inside the hooks (results give train seconds
//     with and without it, so rays/s stays honest for methods whose hooks run networks);
//   * checkpoints: their state travels with the trainer's so that resuming continues exactly;
//   * results.json: a record of what they used (weights and their sha256, "random-init").

#include <ATen/ATen.h>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/json_config.h"
#include "core/scene.h"
#include "engine/field/patch_sampler.h"

namespace wsnerf {

class CameraTrajectories;
class RadianceField;
struct TrainerOptions;

// What the trainer rendered for one patch batch; tensors carry gradients (except where noted).
struct PatchRenders {
  int num_virtual_cameras = 1;
  at::Tensor blurry;         // [P,s,s,3] sRGB synthesized blurry patch (== sharp without blur model)
  at::Tensor sharp;          // [P,s,s,3] sRGB render at the middle pose (the sharp estimate)
  at::Tensor blurry_linear;  // [P,s,s,3] linear mean of the virtual renders
  at::Tensor sharp_linear;   // [P,s,s,3] linear render at the middle pose
  at::Tensor depth;          // [P,s,s] expected depth of the sharp render
  at::Tensor accumulation;   // [P,s,s] opacity of the sharp render
  // The step's scatter patches (sampler.scatter_patches; null when there are none) and their sRGB
  // render at the middle pose [Q,t,t,3], for losses that are per pixel. The reconstruction loss
  // already covers them.
  const PatchBatch* scatter = nullptr;
  at::Tensor scatter_sharp;
};

struct LossTerm {
  std::string name;  // telemetry key, e.g. "loss_guide"
  at::Tensor value;  // scalar, already weighted; added to the total loss
};

// What hooks may look at and change during training (implemented by the Trainer).
class TrainerAccess {
 public:
  virtual ~TrainerAccess() = default;
  virtual const Scene& scene() const = 0;
  // Scene view index of each training slot (slot = row of the sampler and of the trajectories).
  virtual const std::vector<int>& train_views() const = 0;
  virtual int64_t step() const = 0;
  virtual int64_t total_steps() const = 0;
  virtual uint64_t seed() const = 0;
  virtual const std::string& run_dir() const = 0;
  virtual RadianceField& field() = 0;
  // The resolved options (near/far and the contraction already fixed from the scene).
  virtual const TrainerOptions& options() const = 0;
  // The learned exposure trajectories (null without the blur model).
  virtual const CameraTrajectories* trajectories() const = 0;
  // Re-initialises the radiance field (parameters from a generator seeded by seed() and
  // `generation`), its optimizer state and the occupancy grid; trajectories and targets stay.
  virtual void ResetField(int generation) = 0;
  // Sharp estimate of a training slot (middle virtual camera; the given pose without blur
  // model) over the crop (x0, y0, w, h); w or h <= 0 means the full image. No gradient.
  virtual Image RenderTrainCrop(int slot, int x0 = 0, int y0 = 0, int w = 0, int h = 0) = 0;
  // Render of any scene view at its given pose (test views), crop as above. No gradient.
  virtual Image RenderViewCrop(int view, int x0 = 0, int y0 = 0, int w = 0, int h = 0) = 0;
  // The sRGB target the reconstruction loss compares the blurry patch with (B_j at start).
  virtual const at::Tensor& TrainingTarget(int slot) const = 0;
  // The blurry observation of a slot as read from the scene (never replaced).
  virtual const at::Tensor& BlurryImage(int slot) const = 0;
  virtual void SetTrainingTarget(int slot, const at::Tensor& srgb) = 0;
};

class TrainerHooks {
 public:
  virtual ~TrainerHooks() = default;
  // Before the first iteration (also after a resume, with step() = resumed step).
  virtual void OnStart(TrainerAccess& /*trainer*/) {}
  // Weight of the reconstruction loss L_recon (MSE of blurry patch vs target) at `step`.
  virtual double ReconstructionWeight(int64_t /*step*/) const { return 1.0; }
  // Additional loss terms on the rendered patches.
  virtual std::vector<LossTerm> ExtraLoss(const PatchBatch& /*batch*/,
                                          const PatchRenders& /*renders*/, int64_t /*step*/,
                                          TrainerAccess& /*trainer*/) {
    return {};
  }
  // Periodic callbacks: OnSchedule(name, ...) runs after the optimizer step of every iteration
  // whose completed count is a multiple of `every`, in the order listed. Its scalars are
  // written as one telemetry event line; the loss window and the regular lines are untouched.
  struct Schedule {
    std::string name;
    int64_t every = 0;  // 0 = never
  };
  virtual std::vector<Schedule> Schedules() const { return {}; }
  virtual std::map<std::string, double> OnSchedule(const std::string& /*name*/,
                                                   int64_t /*completed_steps*/,
                                                   TrainerAccess& /*trainer*/) {
    return {};
  }
  // Scalars for the telemetry line of the current step (keys are prefixed by nothing: choose
  // distinct names).
  virtual std::map<std::string, double> Telemetry() const { return {}; }
  // After the last iteration, before test views are rendered.
  virtual void OnFinish(TrainerAccess& /*trainer*/) {}
  // Record for results.json (e.g. {"controller": WeightsRecord, "nafnet": ...}).
  virtual Json ResultsRecord() const { return Json::object(); }
  // Checkpointed state, including the hooks' own networks and optimizers (see
  // OptimizerToTensor in checkpoint.h). LoadState must validate keys and shapes (RequireState)
  // and throw a UserError naming the key.
  virtual std::map<std::string, at::Tensor> State() const { return {}; }
  virtual void LoadState(const std::map<std::string, at::Tensor>& /*state*/) {}
};

}  // namespace wsnerf
