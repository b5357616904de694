#include "engine/field/patch_sampler.h"

#include <sstream>

#include "core/error.h"

namespace wsnerf {

void PatchSamplerOptions::Check() const {
  WSNERF_USER_CHECK(patch_size >= 1 && patch_size <= 512,
                    "sampler.patch_size must be in [1, 512], got ", patch_size);
  WSNERF_USER_CHECK(num_patches >= 1 && num_patches <= 4096,
                    "sampler.num_patches must be in [1, 4096], got ", num_patches);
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
  WSNERF_USER_CHECK(image.size(0) >= options_.patch_size && image.size(1) >= options_.patch_size,
                    "patch sampler: image ", slot, " (", image.size(1), "x", image.size(0),
                    ") is smaller than sampler.patch_size ", options_.patch_size);
  images_[slot] = image.to(at::kFloat).contiguous();
}

at::Tensor PatchPixels(int x0, int y0, int w, int h) {
  at::Tensor xs = at::arange(w, at::kFloat) + (x0 + 0.5f);
  at::Tensor ys = at::arange(h, at::kFloat) + (y0 + 0.5f);
  std::vector<at::Tensor> grid = at::meshgrid({ys, xs}, "ij");
  return at::stack({grid[1].reshape({-1}), grid[0].reshape({-1})}, 1);
}

PatchBatch PatchSampler::Sample() {
  const int s = options_.patch_size;
  PatchBatch batch;
  batch.patch_size = s;
  std::vector<at::Tensor> pixels, targets;
  for (int p = 0; p < options_.num_patches; ++p) {
    // Integer draws by modulo of 64-bit words: platform independent, unlike std distributions.
    const int slot = static_cast<int>(rng_() % images_.size());
    const at::Tensor& image = images_[slot];
    const int64_t h = image.size(0), w = image.size(1);
    const int x0 = static_cast<int>(rng_() % static_cast<uint64_t>(w - s + 1));
    const int y0 = static_cast<int>(rng_() % static_cast<uint64_t>(h - s + 1));
    batch.slots.push_back(slot);
    batch.x0.push_back(x0);
    batch.y0.push_back(y0);
    pixels.push_back(PatchPixels(x0, y0, s, s));
    targets.push_back(image.narrow(0, y0, s).narrow(1, x0, s));
  }
  batch.pixels = at::cat(pixels, 0);
  batch.targets = at::stack(targets, 0).contiguous();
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
