#pragma once
// The 2D deblurred estimates D_j of every training view that a guided method trains towards
// (SPEC 6 "2D executor"): D_j = N0(B_j) at the start, refreshed as D_j = Ng([B_j, S_j]) from the
// blurry observation B_j and the radiance field's current sharp render S_j at the boundaries of
// DeepDeblurRF's alternation cycles. The executors are plain functions here so that this logic
// is tested without trained networks; methods bind them to NAFNet (deblur_training.h).

#include <ATen/ATen.h>

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "core/json_config.h"
#include "engine/field/patch_sampler.h"
#include "engine/trainer/trainer_hooks.h"

namespace wsnerf {

// HxWx3 sRGB blurry image -> HxWx3 sRGB deblurred estimate.
using InitialDeblurFn = std::function<at::Tensor(const at::Tensor& blurry)>;
// (blurry, current sharp render), both HxWx3 sRGB -> HxWx3 sRGB refined estimate.
using GuidedDeblurFn = std::function<at::Tensor(const at::Tensor& blurry, const at::Tensor& render)>;

// DeepDeblurRF's alternation (notes/deepdeblurrf.md 1.2): `cycles` radiance-field
// constructions whose lengths follow `cycle_weights` (the official 10k,10k,10k,10k,20k is
// 1,1,1,1,2); D is refreshed by Ng at the boundary after each cycle but the last.
struct GuideCycleOptions {
  int cycles = 5;                                     // radiance-field constructions
  std::vector<double> cycle_weights = {1, 1, 1, 1, 2};  // relative lengths, one per cycle
  // Re-initialise the field at each boundary (the official code trains every cycle from
  // scratch). Off by default: at our short schedules the last cycle alone would be too short.
  bool restart_field = false;
  void Check() const;
};

// Reads {"cycles", "cycle_weights", "restart_field"} (unknown keys are errors) and back.
void ReadGuideCycleOptions(JsonObjectReader reader, GuideCycleOptions* options);
Json GuideCycleOptionsToJson(const GuideCycleOptions& options);

// Completed-step counts after which D is refreshed (ascending, cycles - 1 of them, each >= 1).
std::vector<int64_t> CycleBoundaries(const GuideCycleOptions& options, int64_t total_steps);
// Largest period that hits every boundary (their gcd): the hooks' schedule period.
int64_t BoundaryPeriod(const std::vector<int64_t>& boundaries);

class GuideTargets {
 public:
  GuideTargets(InitialDeblurFn initial, GuidedDeblurFn guided);

  // D_j = N0(B_j) for every training slot, unless a checkpoint already restored them.
  void Initialize(TrainerAccess& trainer);
  // D_j = Ng([B_j, S_j]); returns the mean absolute change of D over all slots.
  double Refresh(TrainerAccess& trainer);

  bool initialized() const { return !images_.empty(); }
  int num_slots() const { return static_cast<int>(images_.size()); }
  int refreshes() const { return refreshes_; }
  const at::Tensor& Image(int slot) const { return images_.at(slot); }
  // The D pixels of a patch batch: [P, s, s, 3] (no gradient).
  at::Tensor Patches(const PatchBatch& batch) const;
  // A crop of D_slot: [h, w, 3].
  at::Tensor Crop(int slot, int x0, int y0, int w, int h) const;

  // Named tensors "<prefix>d.<slot>", "<prefix>refreshes" and back (validated).
  void AppendState(const std::string& prefix, std::map<std::string, at::Tensor>* state) const;
  void LoadState(const std::string& prefix, const std::map<std::string, at::Tensor>& state,
                 int num_slots);

 private:
  InitialDeblurFn initial_;
  GuidedDeblurFn guided_;
  std::vector<at::Tensor> images_;
  int refreshes_ = 0;
};

}  // namespace wsnerf
