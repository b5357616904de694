#include "networks/guide_targets.h"

#include <cstring>
#include <numeric>

#include "core/error.h"
#include "core/image.h"
#include "engine/trainer/checkpoint.h"

namespace wsnerf {

void GuideCycleOptions::Check() const {
  WSNERF_USER_CHECK(cycles >= 1, "guide cycles must be >= 1 (got ", cycles, ")");
  WSNERF_USER_CHECK(static_cast<int>(cycle_weights.size()) == cycles, "guide cycle_weights has ",
                    cycle_weights.size(), " entries but cycles is ", cycles);
  for (double w : cycle_weights) {
    WSNERF_USER_CHECK(w > 0, "guide cycle_weights must be positive (got ", w, ")");
  }
}

void ReadGuideCycleOptions(JsonObjectReader reader, GuideCycleOptions* options) {
  reader.Read("cycles", &options->cycles);
  reader.Read("cycle_weights", &options->cycle_weights);
  reader.Read("restart_field", &options->restart_field);
  reader.Finish();
}

Json GuideCycleOptionsToJson(const GuideCycleOptions& options) {
  return {{"cycles", options.cycles},
          {"cycle_weights", options.cycle_weights},
          {"restart_field", options.restart_field}};
}

std::vector<int64_t> CycleBoundaries(const GuideCycleOptions& options, int64_t total_steps) {
  options.Check();
  const double sum = std::accumulate(options.cycle_weights.begin(), options.cycle_weights.end(), 0.0);
  std::vector<int64_t> boundaries;
  double acc = 0;
  for (int c = 0; c + 1 < options.cycles; ++c) {
    acc += options.cycle_weights[c];
    const int64_t b = static_cast<int64_t>(std::llround(acc / sum * static_cast<double>(total_steps)));
    if (b >= 1 && b < total_steps && (boundaries.empty() || b > boundaries.back())) {
      boundaries.push_back(b);
    }
  }
  return boundaries;
}

int64_t BoundaryPeriod(const std::vector<int64_t>& boundaries) {
  int64_t g = 0;
  for (int64_t b : boundaries) g = std::gcd(g, b);
  return g;
}

GuideTargets::GuideTargets(InitialDeblurFn initial, GuidedDeblurFn guided)
    : initial_(std::move(initial)), guided_(std::move(guided)) {}

void GuideTargets::Initialize(TrainerAccess& trainer) {
  if (initialized()) return;
  const int n = static_cast<int>(trainer.train_views().size());
  images_.clear();
  for (int slot = 0; slot < n; ++slot) {
    const at::Tensor& blurry = trainer.BlurryImage(slot);
    at::Tensor d = initial_(blurry).to(at::kFloat).clamp(0, 1).contiguous();
    WSNERF_CHECK(d.sizes() == blurry.sizes(), "initial deblur changed the image size");
    images_.push_back(d);
  }
}

double GuideTargets::Refresh(TrainerAccess& trainer) {
  WSNERF_CHECK(initialized(), "GuideTargets::Refresh before Initialize");
  double change = 0;
  for (int slot = 0; slot < num_slots(); ++slot) {
    const at::Tensor render = ToSrgb(trainer.RenderTrainCrop(slot)).data;
    at::Tensor d = guided_(trainer.BlurryImage(slot), render).to(at::kFloat).clamp(0, 1).contiguous();
    WSNERF_CHECK(d.sizes() == images_[slot].sizes(), "guided deblur changed the image size");
    change += (d - images_[slot]).abs().mean().item<double>();
    images_[slot] = d;
  }
  ++refreshes_;
  return change / std::max(1, num_slots());
}

at::Tensor GuideTargets::Patches(const PatchBatch& batch) const {
  const int64_t s = batch.patch_size;
  at::Tensor out = at::empty({batch.NumPatches(), s, s, 3}, at::kFloat);
  float* o = out.data_ptr<float>();
  // Row copies rather than a tensor copy per patch: a step may hold hundreds of scatter patches.
  for (int64_t p = 0; p < batch.NumPatches(); ++p) {
    const at::Tensor& image = images_.at(batch.slots[p]);
    const int64_t x0 = batch.x0[p], y0 = batch.y0[p], w = image.size(1);
    WSNERF_CHECK(image.is_contiguous() && image.scalar_type() == at::kFloat && x0 >= 0 &&
                     y0 >= 0 && x0 + s <= w && y0 + s <= image.size(0),
                 "crop outside D");
    const float* source = image.data_ptr<float>();
    for (int64_t dy = 0; dy < s; ++dy, o += 3 * s) {
      std::memcpy(o, source + ((y0 + dy) * w + x0) * 3, sizeof(float) * 3 * s);
    }
  }
  return out;
}

at::Tensor GuideTargets::Crop(int slot, int x0, int y0, int w, int h) const {
  const at::Tensor& image = images_.at(slot);
  WSNERF_CHECK(x0 >= 0 && y0 >= 0 && x0 + w <= image.size(1) && y0 + h <= image.size(0),
               "crop outside D");
  return image.slice(0, y0, y0 + h).slice(1, x0, x0 + w);
}

void GuideTargets::AppendState(const std::string& prefix,
                               std::map<std::string, at::Tensor>* state) const {
  for (int slot = 0; slot < num_slots(); ++slot) {
    (*state)[prefix + "d." + std::to_string(slot)] = images_[slot];
  }
  (*state)[prefix + "refreshes"] = at::full({1}, refreshes_, at::kLong);
}

void GuideTargets::LoadState(const std::string& prefix,
                             const std::map<std::string, at::Tensor>& state, int num_slots) {
  std::vector<at::Tensor> images;
  for (int slot = 0; slot < num_slots; ++slot) {
    const at::Tensor& d = RequireState(state, prefix + "d." + std::to_string(slot));
    WSNERF_USER_CHECK(d.dim() == 3 && d.size(2) == 3 && d.scalar_type() == at::kFloat,
                      "checkpoint hook state '", prefix, "d.", slot, "' is not an HxWx3 image");
    WSNERF_USER_CHECK(at::isfinite(d).all().item<bool>(), "checkpoint hook state '", prefix, "d.",
                      slot, "' holds NaN/Inf");
    images.push_back(d.contiguous());
  }
  refreshes_ = static_cast<int>(RequireState(state, prefix + "refreshes", {1}).item<int64_t>());
  images_ = std::move(images);
}

}  // namespace wsnerf
