#pragma once
// Drop packed samples that cannot contribute before the field is queried with gradients
// (nerfacc's render_visibility): a cheap no-grad density pass gives every marched sample its
// alpha_i = 1 - exp(-sigma_i dt_i) and the transmittance in front of it T_i = prod_{j<i}(1 -
// alpha_j); a sample is kept when T_i >= early_stop_eps (the ray is not yet opaque) and
// alpha_i >= alpha_threshold. Behind walls this removes most samples of a room scene, so the
// gradient pass (hash encoding + both MLPs forward and backward, ~4x a density-only forward) sees
// only the samples near the first surface.

#include "engine/field/ray_marching.h"

#include <ATen/ATen.h>

namespace wsnerf {

struct PruneOptions {
  double early_stop_eps = 1e-4;  // 0 = keep samples behind opaque surfaces
  double alpha_threshold = 0.0;  // 0 = keep transparent samples in front of the surface
  // Training only (PruneSchedule): the density pass is re-tried every check_every steps and kept
  // in between only while it removed at least min_saving of the marched samples.
  int check_every = 16;
  double min_saving = 0.1;
  bool Enabled() const { return early_stop_eps > 0 || alpha_threshold > 0; }
  void Check() const;
};

// Whether a training step runs the pruning pass. That pass costs a density-only forward (hash
// encoding + density MLP, measured ~14% of a quick-preset step) and, while the field is still
// semi-transparent, removes almost nothing (quick scenes, first 150 steps: 0 of 48 samples per
// ray). So it runs at every check_every-th step, measures what it removed, and runs in between
// only if that was at least min_saving. The state is one flag, stored in checkpoints.
class PruneSchedule {
 public:
  explicit PruneSchedule(const PruneOptions& options) : options_(options) {}
  bool ShouldPrune(int64_t step) const;
  // The pruning options for this step: the configured ones, or pruning off.
  PruneOptions OptionsAt(int64_t step) const;
  // After every step: samples marched and samples kept (only check steps are recorded).
  void Record(int64_t step, int64_t marched, int64_t kept);
  bool active() const { return active_; }
  void set_active(bool active) { active_ = active; }

 private:
  PruneOptions options_;
  bool active_ = true;
};

// sigma, dt: [M] float32 (detached); ray_offsets int64 [R+1]. Returns bool [M]. Fused kernel
// (at::parallel_for over rays, per-ray double products).
at::Tensor ContributingSamples(const at::Tensor& sigma, const at::Tensor& dt,
                               const at::Tensor& ray_offsets, const PruneOptions& options);

// Plain-libtorch reference of the same rule (segment cumulative sums of tau), for parity tests.
at::Tensor ContributingSamplesReference(const at::Tensor& sigma, const at::Tensor& dt,
                                        const at::Tensor& ray_indices,
                                        const at::Tensor& ray_offsets,
                                        const PruneOptions& options);

// The samples where keep is true, still packed per ray (offsets recomputed).
PackedSamples SelectSamples(const PackedSamples& samples, const at::Tensor& keep);

}  // namespace wsnerf
