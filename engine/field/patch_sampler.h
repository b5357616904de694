#pragma once
// Patch-based ray batches (SPEC section 5 "Sampling"): every iteration draws `num_patches`
// square patches of `patch_size` pixels from the training images, so that losses which need
// image structure (SSIM, convolutions of the WS-NeRF guide loss) see whole patches, and
// optionally `scatter_patches` small patches more, for the per-pixel reconstruction loss only:
// at equal rays per step, 64 patches of 4 px instead of 4 of 16 px gave sharp-oracle +2.3 and
// +1.5 dB in 600 steps at equal time (quick motion scenes of tuning seeds 100 and 101), because a
// step then sees 64 places of the scene instead of 4.

#include <ATen/ATen.h>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace wsnerf {

struct PatchSamplerOptions {
  // Side of one square patch in pixels (the paper: 4096 rays per iteration, e.g. 16 x 16 x 16).
  int patch_size = 16;
  // Patches per iteration.
  int num_patches = 16;
  // Side and count of the scatter patches drawn after them (0 = none). The losses on image
  // structure never see them.
  int scatter_patch_size = 4;
  int scatter_patches = 0;
  void Check() const;
  int RaysPerBatch() const {
    return patch_size * patch_size * num_patches +
           scatter_patch_size * scatter_patch_size * scatter_patches;
  }
};

// One batch: P patches of s x s pixels, rays in patch-major, row-major order.
struct PatchBatch {
  int patch_size = 0;
  std::vector<int> slots;   // per patch: index into the sampler's image list (training slot)
  std::vector<int> x0, y0;  // per patch: top-left pixel
  at::Tensor pixels;        // float32 [P*s*s, 2]: (u, v) pixel centres (x + 0.5, y + 0.5)
  at::Tensor targets;       // float32 [P, s, s, 3]: target colours (sRGB) of the patch pixels
  int64_t NumPatches() const { return static_cast<int64_t>(slots.size()); }
  int64_t NumRays() const { return NumPatches() * patch_size * patch_size; }
};

// Draws patches uniformly over images (each image equally likely) and over positions. The
// generator state is serializable so that a resumed run draws the same batches.
class PatchSampler {
 public:
  // images: float32 HxWx3 targets, one per training slot; all at least patch_size in each side.
  PatchSampler(const PatchSamplerOptions& options, std::vector<at::Tensor> images,
               uint64_t seed);
  PatchBatch Sample();
  // The scatter patches of the same step (drawn after Sample(); none when scatter_patches = 0, so
  // that a sampler without them draws exactly what it drew before they existed).
  PatchBatch SampleScatter();
  // Replaces the target image of one slot (e.g. a refreshed 2D deblurred estimate).
  void SetImage(int slot, const at::Tensor& image);
  const at::Tensor& Image(int slot) const { return images_.at(slot); }
  int NumImages() const { return static_cast<int>(images_.size()); }
  const PatchSamplerOptions& options() const { return options_; }
  std::string SaveState() const;
  void LoadState(const std::string& state);

 private:
  PatchSamplerOptions options_;
  std::vector<at::Tensor> images_;
  PatchBatch Draw(int patch_size, int num_patches);

  std::mt19937_64 rng_;
};

// Pixel centres of a patch (x0, y0, w x h), row-major: float32 [w*h, 2].
at::Tensor PatchPixels(int x0, int y0, int w, int h);

}  // namespace wsnerf
