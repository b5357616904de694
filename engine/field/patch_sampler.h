#pragma once
// Patch-based ray batches (SPEC section 5 "Sampling"): every iteration draws `num_patches`
// square patches of `patch_size` pixels from the training images, so that losses which need
// image structure (SSIM, convolutions of the WS-NeRF guide loss) see whole patches.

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
  void Check() const;
  int RaysPerBatch() const { return patch_size * patch_size * num_patches; }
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
  std::mt19937_64 rng_;
};

// Pixel centres of a patch (x0, y0, w x h), row-major: float32 [w*h, 2].
at::Tensor PatchPixels(int x0, int y0, int w, int h);

}  // namespace wsnerf
