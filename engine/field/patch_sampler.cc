#include "engine/field/patch_sampler.h"

#include <algorithm>
#include <cstring>
#include <sstream>

#include "core/error.h"

namespace wsnerf {

void PatchSamplerOptions::Check() const {
  WSNERF_USER_CHECK(patch_size >= 1 && patch_size <= 512,
                    "sampler.patch_size must be in [1, 512], got ", patch_size);
  WSNERF_USER_CHECK(num_patches >= 1 && num_patches <= 4096,
                    "sampler.num_patches must be in [1, 4096], got ", num_patches);
  WSNERF_USER_CHECK(scatter_patch_size >= 1 && scatter_patch_size <= 512,
                    "sampler.scatter_patch_size must be in [1, 512], got ", scatter_patch_size);
  WSNERF_USER_CHECK(scatter_patches >= 0 && scatter_patches <= 65536,
                    "sampler.scatter_patches must be in [0, 65536], got ", scatter_patches);
}

PatchSampler::PatchSampler(const PatchSamplerOptions& options, std::vector<at::Tensor> images,
                           uint64_t seed)
    : options_(options), images_(std::move(images)), rng_(seed) {
  options_.Check();
  WSNERF_USER_CHECK(!images_.empty(), "patch sampler: no training images");
  for (size_t i = 0; i < images_.size(); ++i) SetImage(static_cast<int>(i), images_[i]);
}

void PatchSampler::SetImage(int slot, const at::Tensor& image) {
  WSNERF_CHECK(slot >= 0 && slot < NumImages(), "bad slot ", slot);
  WSNERF_CHECK(image.dim() == 3 && image.size(2) == 3, "patch sampler: image must be HxWx3");
  const int side = std::max(options_.patch_size,
                            options_.scatter_patches > 0 ? options_.scatter_patch_size : 0);
  WSNERF_USER_CHECK(image.size(0) >= side && image.size(1) >= side, "patch sampler: image ", slot,
                    " (", image.size(1), "x", image.size(0),
                    ") is smaller than the sampler's patches (", side, " px)");
  images_[slot] = image.to(at::kFloat).contiguous();
}

at::Tensor PatchPixels(int x0, int y0, int w, int h) {
  at::Tensor xs = at::arange(w, at::kFloat) + (x0 + 0.5f);
  at::Tensor ys = at::arange(h, at::kFloat) + (y0 + 0.5f);
  std::vector<at::Tensor> grid = at::meshgrid({ys, xs}, "ij");
  return at::stack({grid[1].reshape({-1}), grid[0].reshape({-1})}, 1);
}

PatchBatch PatchSampler::Sample() { return Draw(options_.patch_size, options_.num_patches); }

PatchBatch PatchSampler::SampleScatter() {
  if (options_.scatter_patches == 0) {
    PatchBatch none;
    none.patch_size = options_.scatter_patch_size;
    return none;
  }
  return Draw(options_.scatter_patch_size, options_.scatter_patches);
}

// Filled element by element rather than with tensor ops per patch: with hundreds of small
// patches per step the per-op overhead (~20 us each) was a third of a step, and the values
// (x + 0.5 in float, copied targets) are the same bits either way.
PatchBatch PatchSampler::Draw(int s, int num_patches) {
  PatchBatch batch;
  batch.patch_size = s;
  const int64_t per_patch = static_cast<int64_t>(s) * s;
  batch.pixels = at::empty({num_patches * per_patch, 2}, at::kFloat);
  batch.targets = at::empty({num_patches, s, s, 3}, at::kFloat);
  float* pixels = batch.pixels.data_ptr<float>();
  float* targets = batch.targets.data_ptr<float>();
  for (int p = 0; p < num_patches; ++p) {
    // Integer draws by modulo of 64-bit words: platform independent, unlike std distributions.
    const int slot = static_cast<int>(rng_() % images_.size());
    const at::Tensor& image = images_[slot];
    const int64_t h = image.size(0), w = image.size(1);
    const int x0 = static_cast<int>(rng_() % static_cast<uint64_t>(w - s + 1));
    const int y0 = static_cast<int>(rng_() % static_cast<uint64_t>(h - s + 1));
    batch.slots.push_back(slot);
    batch.x0.push_back(x0);
    batch.y0.push_back(y0);
    const float* source = image.data_ptr<float>();  // contiguous HxWx3 (SetImage)
    for (int dy = 0; dy < s; ++dy) {
      for (int dx = 0; dx < s; ++dx) {
        *pixels++ = static_cast<float>(dx) + (static_cast<float>(x0) + 0.5f);
        *pixels++ = static_cast<float>(dy) + (static_cast<float>(y0) + 0.5f);
      }
      std::memcpy(targets, source + ((y0 + dy) * w + x0) * 3, sizeof(float) * 3 * s);
      targets += 3 * s;
    }
  }
  return batch;
}

std::string PatchSampler::SaveState() const {
  std::ostringstream out;
  out << rng_;
  return out.str();
}

void PatchSampler::LoadState(const std::string& state) {
  std::istringstream in(state);
  in >> rng_;
  WSNERF_USER_CHECK(!in.fail(), "patch sampler: corrupt generator state in checkpoint");
}

}  // namespace wsnerf
