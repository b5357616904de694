#include "engine/blur/deformable_kernel.h"

#include <ATen/CPUGeneratorImpl.h>

#include <cmath>

#include "core/error.h"

namespace wsnerf {
namespace {

constexpr int kOutputsPerPoint = 5;  // origin offset (2), pixel offset (2), logit (1)
constexpr double kPi = 3.14159265358979323846;

// Xavier-normal weights (gain 1) and zero bias from `gen` (the official init_linear_weights).
torch::nn::Linear MakeLinear(int in, int out, at::Generator& gen) {
  torch::nn::Linear layer(in, out);
  at::NoGradGuard no_grad;
  const double std = std::sqrt(2.0 / (in + out));
  layer->weight.copy_(at::randn({out, in}, gen, at::kFloat) * std);
  layer->bias.zero_();
  return layer;
}

// The official alignment loss: the reference point's offsets pulled to zero.
at::Tensor AlignTerm(const at::Tensor& pixel_offsets, const at::Tensor& origin_offsets) {
  return pixel_offsets.select(1, 0).abs().mean() + 10.0 * origin_offsets.select(1, 0).abs().mean();
}

}  // namespace

BlurKernel ParseBlurKernel(const std::string& name, const std::string& context) {
  return ParseEnum<BlurKernel>(name, context);
}

std::string BlurKernelName(BlurKernel kernel) {
  return EnumName(kernel);
}

void DeformableKernelOptions::Check() const {
  WSNERF_USER_CHECK(num_points >= 2 && num_points <= 64,
                    "trainer.kernel.num_points must be in [2, 64], got ", num_points);
  WSNERF_USER_CHECK(view_embedding >= 0 && view_embedding <= 1024,
                    "trainer.kernel.view_embedding must be in [0, 1024], got ", view_embedding);
  WSNERF_USER_CHECK(point_frequencies >= 0 && point_frequencies <= 16 && pixel_frequencies >= 0 &&
                        pixel_frequencies <= 16,
                    "trainer.kernel.point_frequencies and pixel_frequencies must be in [0, 16], "
                    "got ", point_frequencies, " and ", pixel_frequencies);
  WSNERF_USER_CHECK(hidden_layers >= 1 && hidden_layers <= 16,
                    "trainer.kernel.hidden_layers must be in [1, 16], got ", hidden_layers);
  WSNERF_USER_CHECK(hidden_width >= 1 && hidden_width <= 4096,
                    "trainer.kernel.hidden_width must be in [1, 4096], got ", hidden_width);
  WSNERF_USER_CHECK(std::isfinite(window) && window > 0,
                    "trainer.kernel.window must be > 0 pixels, got ", window);
  WSNERF_USER_CHECK(std::isfinite(init_radius) && init_radius >= 0,
                    "trainer.kernel.init_radius must be >= 0, got ", init_radius);
  WSNERF_USER_CHECK(std::isfinite(jitter) && jitter >= 0,
                    "trainer.kernel.jitter must be >= 0 pixels, got ", jitter);
  WSNERF_USER_CHECK(std::isfinite(origin_scale) && origin_scale >= 0,
                    "trainer.kernel.origin_scale must be >= 0, got ", origin_scale);
  WSNERF_USER_CHECK(std::isfinite(align_weight) && align_weight >= 0,
                    "trainer.kernel.align_weight must be >= 0, got ", align_weight);
  WSNERF_USER_CHECK(align_end_fraction >= 0 && align_end_fraction <= 1,
                    "trainer.kernel.align_end_fraction must be in [0, 1], got ", align_end_fraction);
  WSNERF_USER_CHECK(start_fraction >= 0 && start_fraction < 1,
                    "trainer.kernel.start_fraction must be in [0, 1), got ", start_fraction);
}

at::Tensor PositionalEncoding(const at::Tensor& x, int frequencies) {
  std::vector<at::Tensor> parts = {x};
  for (int i = 0; i < frequencies; ++i) {
    const double f = std::ldexp(1.0, i);
    parts.push_back(at::sin(x * f));
    parts.push_back(at::cos(x * f));
  }
  return at::cat(parts, -1);
}

DeformableKernel::DeformableKernel(int num_views, const DeformableKernelOptions& options,
                                   uint64_t seed)
    : options_(options), num_views_(num_views) {
  options_.Check();
  WSNERF_CHECK(num_views >= 1, "DeformableKernel: no views");
  at::Generator gen = at::make_generator<at::CPUGeneratorImpl>(seed);
  const int k = options_.num_points;
  canonical_ = register_parameter(
      "canonical", at::randn({num_views, k, 2}, gen, at::kFloat) * options_.init_radius);
  view_embeddings_ = register_parameter(
      "view_embeddings", at::zeros({num_views, options_.view_embedding}, at::kFloat));
  const int in = 2 * (1 + 2 * options_.point_frequencies) + options_.view_embedding +
                 2 * (1 + 2 * options_.pixel_frequencies);
  int width = in;
  for (int i = 0; i < options_.hidden_layers; ++i) {
    trunk_.push_back(register_module("trunk_" + std::to_string(i),
                                     MakeLinear(width, options_.hidden_width, gen)));
    width = options_.hidden_width;
  }
  head_hidden_ = register_module("head_hidden",
                                 MakeLinear(in + options_.hidden_width, options_.hidden_width, gen));
  head_out_ = register_module("head_out", MakeLinear(options_.hidden_width, kOutputsPerPoint, gen));
}

KernelOutput DeformableKernel::Forward(const at::Tensor& slots, const at::Tensor& pixels,
                                       const at::Tensor& image_sizes, bool jitter) const {
  const int64_t n = slots.size(0);
  const int64_t k = options_.num_points;
  WSNERF_CHECK(pixels.dim() == 2 && pixels.size(0) == n && pixels.size(1) == 2 &&
                   image_sizes.sizes() == pixels.sizes(),
               "DeformableKernel: slots [N], pixels [N,2] and image_sizes [N,2] disagree");
  at::Tensor idx = slots.to(at::kLong);
  // Canonical points, bounded by the window (pixels), jittered in training.
  at::Tensor points = at::tanh(canonical_.index_select(0, idx)) * options_.window;  // [N,K,2]
  if (jitter && options_.jitter > 0) points = points + at::randn_like(points) * options_.jitter;
  std::vector<at::Tensor> inputs = {
      PositionalEncoding(points * (kPi / options_.window), options_.point_frequencies)};
  if (options_.view_embedding > 0) {
    inputs.push_back(view_embeddings_.index_select(0, idx).unsqueeze(1).expand(
        {n, k, options_.view_embedding}));
  }
  // Pixel coordinate mapped to [-pi, pi) over the image (the official spatial embedding).
  at::Tensor spatial = pixels.to(at::kFloat) / image_sizes.to(at::kFloat) * (2 * kPi) - kPi;
  at::Tensor spatial_code = PositionalEncoding(spatial, options_.pixel_frequencies);
  inputs.push_back(spatial_code.unsqueeze(1).expand({n, k, spatial_code.size(-1)}));
  at::Tensor x = at::cat(inputs, -1);  // [N,K,in]
  at::Tensor h = x;
  auto linear = [](const torch::nn::Linear& layer, const at::Tensor& in) {
    return at::linear(in, layer->weight, layer->bias);
  };
  for (const auto& layer : trunk_) h = at::relu(linear(layer, h));
  h = at::relu(linear(head_hidden_, at::cat({x, h}, -1)));
  at::Tensor out = linear(head_out_, h);  // [N,K,5]
  at::Tensor origin = out.narrow(-1, 0, 2) * options_.origin_scale;
  at::Tensor pixel = out.narrow(-1, 2, 2) + points;
  KernelOutput result;
  result.weights = at::softmax(out.select(-1, 4), -1);
  if (options_.anchor_first_point) {
    // Point 0 is the original ray: exactly zero offsets (and no gradient through them).
    at::Tensor zero = at::zeros({n, 1, 2}, out.options());
    pixel = at::cat({zero, pixel.narrow(1, 1, k - 1)}, 1);
    origin = at::cat({zero, origin.narrow(1, 1, k - 1)}, 1);
  }
  result.pixel_offsets = pixel;
  result.origin_offsets = origin;
  result.align = AlignTerm(pixel, origin);
  return result;
}

KernelOutput DeformableKernel::ForBatch(const PatchBatch& batch, const TrainingCameras& cameras,
                                        bool jitter) const {
  const int64_t p = batch.NumPatches();
  const int64_t per_patch = static_cast<int64_t>(batch.patch_size) * batch.patch_size;
  std::vector<int64_t> slots(p * per_patch);
  std::vector<float> sizes(p * per_patch * 2);
  for (int64_t i = 0; i < p; ++i) {
    const Camera& camera = cameras.camera(batch.slots[i]);
    for (int64_t j = 0; j < per_patch; ++j) {
      slots[i * per_patch + j] = batch.slots[i];
      sizes[2 * (i * per_patch + j)] = static_cast<float>(camera.width);
      sizes[2 * (i * per_patch + j) + 1] = static_cast<float>(camera.height);
    }
  }
  at::Tensor slot_tensor = at::tensor(slots, at::kLong);
  at::Tensor size_tensor = at::tensor(sizes, at::kFloat).view({-1, 2});
  return Forward(slot_tensor, batch.pixels, size_tensor, jitter);
}

Rays KernelBatchRays(const PatchBatch& batch, const TrainingCameras& cameras,
                     const KernelOutput& kernel) {
  const int64_t p = batch.NumPatches();
  const int64_t per_patch = static_cast<int64_t>(batch.patch_size) * batch.patch_size;
  const int64_t k = kernel.NumPoints();
  WSNERF_CHECK(kernel.pixel_offsets.size(0) == p * per_patch,
               "KernelBatchRays: kernel has ", kernel.pixel_offsets.size(0), " pixels, batch ",
               p * per_patch);
  std::vector<float> inv_focal(p * 2);
  for (int64_t i = 0; i < p; ++i) {
    const Camera& camera = cameras.camera(batch.slots[i]);
    inv_focal[2 * i] = static_cast<float>(1.0 / camera.fx);
    inv_focal[2 * i + 1] = static_cast<float>(1.0 / camera.fy);
  }
  at::Tensor slots = at::tensor(std::vector<int64_t>(batch.slots.begin(), batch.slots.end()),
                                at::kLong);
  at::Tensor pose = cameras.poses().index_select(0, slots);  // [P,4,4]
  at::Tensor rotation = pose.narrow(1, 0, 3).narrow(2, 0, 3);  // [P,3,3]
  at::Tensor translation = pose.narrow(1, 0, 3).select(2, 3);  // [P,3]
  at::Tensor base = BatchCameraFrameDirections(batch, cameras).view({p, per_patch, 1, 3});
  at::Tensor scale = at::tensor(inv_focal, at::kFloat).view({p, 1, 1, 2});
  at::Tensor pixel = kernel.pixel_offsets.view({p, per_patch, k, 2});
  at::Tensor origin = kernel.origin_offsets.view({p, per_patch, k, 2});
  at::Tensor zero = at::zeros({p, per_patch, k, 1}, pixel.options());
  at::Tensor camera_dirs = base + at::cat({pixel * scale - origin, zero}, -1);  // [P,R,K,3]
  at::Tensor camera_origins = at::cat({origin, zero}, -1);                      // [P,R,K,3]
  Rays rays;
  rays.directions = at::einsum("pij,prkj->prki", {rotation, camera_dirs}).reshape({-1, 3});
  rays.origins = (at::einsum("pij,prkj->prki", {rotation, camera_origins}) +
                  translation.view({p, 1, 1, 3}))
                     .reshape({-1, 3});
  return rays;
}

KernelOutput ConcatKernelOutputs(const KernelOutput& a, const KernelOutput& b) {
  WSNERF_CHECK(a.NumPoints() == b.NumPoints(), "ConcatKernelOutputs: ", a.NumPoints(), " and ",
               b.NumPoints(), " points");
  KernelOutput out;
  out.pixel_offsets = at::cat({a.pixel_offsets, b.pixel_offsets}, 0);
  out.origin_offsets = at::cat({a.origin_offsets, b.origin_offsets}, 0);
  out.weights = at::cat({a.weights, b.weights}, 0);
  out.align = AlignTerm(out.pixel_offsets, out.origin_offsets);
  return out;
}

at::Tensor WeightedOverPoints(const at::Tensor& linear, const at::Tensor& weights) {
  const int64_t k = weights.size(1);
  WSNERF_CHECK(linear.size(0) == weights.size(0) * k, "WeightedOverPoints: ", linear.size(0),
               " renders for ", weights.size(0), " pixels x ", k, " points");
  return (linear.view({-1, k, linear.size(-1)}) * weights.unsqueeze(-1)).sum(1);
}

}  // namespace wsnerf
