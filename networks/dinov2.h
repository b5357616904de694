#pragma once
// DINOv2 ViT-S/14 (facebookresearch/dinov2 `dinov2_vits14`, notes/architectures.md 3): the frozen
// semantic backbone of the world-state observer (SPEC 6). The architecture is exact so that the
// official weights load:
//   patch_embed.proj  Conv2d(3, D, 14, stride 14) -> tokens in row-major (h, w) order
//   x = [cls_token, patches] + interpolated pos_embed
//   blocks.i: x += ls1(attn(norm1(x))); x += ls2(mlp(norm2(x)))   (LayerScale, exact GELU)
//   norm -> cls = x[:, 0], patches = x[:, 1:]
// The position embedding is interpolated exactly as the torch-hub model does (bicubic with the
// scale factors (grid + 0.1) / sqrt(N), antialias off, align_corners false; skipped for a square
// image with the pretrain grid). Current HF transformers interpolates with `size=` instead, which
// differs slightly off 518x518; we follow the hub for both key schemes.
//
// The module's state-dict names are the torch-hub names (cls_token, pos_embed, mask_token,
// patch_embed.proj.*, blocks.N.{norm1,attn.qkv,attn.proj,ls1.gamma,norm2,mlp.fc1,mlp.fc2,
// ls2.gamma}.*, norm.*), 175 tensors for ViT-S/14.

#include <ATen/ATen.h>
#include <torch/nn/module.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/normalization.h>
#include <torch/nn/pimpl.h>

#include <cstdint>
#include <string>

#include "core/json_config.h"

namespace wsnerf {

struct Dinov2Options {
  // Token width D (ViT-S: 384).
  int embed_dim = 384;
  // Number of transformer blocks.
  int depth = 12;
  // Attention heads; embed_dim must be a multiple of it (ViT-S: 6 heads of 64).
  int num_heads = 6;
  // Side of the square patches in pixels; image sides must be multiples of it.
  int patch_size = 14;
  // MLP hidden width = int(embed_dim * mlp_ratio).
  double mlp_ratio = 4.0;
  // Side of the pretraining patch grid (518 / 14): pos_embed has pretrain_grid^2 + 1 rows.
  int pretrain_grid = 37;
  // LayerScale gamma of a random init (the DINOv2 training default; the hub builds with 1.0,
  // which loaded weights overwrite anyway). Must be > 0: 0 means "no LayerScale" in the hub,
  // whose keys would then differ.
  double layer_scale_init = 1e-5;
  // LayerNorm epsilon.
  double norm_eps = 1e-6;
  // The hub's interpolation offset added to the target grid before dividing by the pretrain
  // grid; 0 interpolates to the output size instead (the hub's `size=` path).
  double interpolate_offset = 0.1;

  void Check() const;
};

struct Dinov2Tokens {
  at::Tensor cls;      // [N, D] after the final norm
  at::Tensor patches;  // [N, h*w, D] after the final norm, row-major over the patch grid
};

class Dinov2Impl : public torch::nn::Module {
 public:
  // Initialised with the hub's scheme (InitWeights) from the global generator, like any
  // libtorch module, or from a generator seeded with `seed`.
  explicit Dinov2Impl(const Dinov2Options& options = {});
  Dinov2Impl(const Dinov2Options& options, uint64_t seed);

  // images [N,3,H,W], ImageNet-normalised, H and W positive multiples of patch_size (UserError
  // otherwise).
  Dinov2Tokens Forward(const at::Tensor& images);

  // The position embedding added to the tokens of an image of grid_h x grid_w patches:
  // [1, 1 + grid_h*grid_w, D] (the hub's interpolate_pos_encoding, computed in float32).
  at::Tensor PositionEmbedding(int64_t grid_h, int64_t grid_w) const;

  // Re-initialises every parameter with the hub's scheme from a generator seeded with `seed`
  // (deterministic): pos_embed and Linear weights trunc_normal(std .02, bounds +-2), Linear
  // biases 0, cls_token normal(std 1e-6), mask_token 0, LayerNorm (1, 0), LayerScale
  // layer_scale_init, patch conv PyTorch's default (uniform +-1/sqrt(fan_in)). The values are
  // not PyTorch's for the same seed (a different random stream), the distributions are.
  void InitWeights(uint64_t seed);

  const Dinov2Options& options() const { return options_; }

 private:
  void Build();  // registers the modules and parameters (values still libtorch's defaults)
  void InitWeightsFrom(at::Generator& generator);

  Dinov2Options options_;
  torch::nn::Conv2d patch_proj_{nullptr};  // registered as patch_embed.proj
  at::Tensor cls_token_, pos_embed_, mask_token_;
  torch::nn::ModuleList blocks_{nullptr};  // transformer blocks (defined in dinov2.cc)
  torch::nn::LayerNorm norm_{nullptr};
};
TORCH_MODULE(Dinov2);

// Loads torch-hub (`blocks.0.attn.qkv.weight`, `ls1.gamma`, ...) or HF
// (`embeddings.patch_embeddings.projection.weight`, `encoder.layer.0.attention...`) key names
// from safetensors, detected from the keys (HF query/key/value are concatenated into qkv);
// refuses missing/extra keys, wrong shapes, non-float dtypes and non-finite values (FileError
// with path and key). mask_token (unused at inference; absent from HF models built with
// use_mask_token false) may be missing. Returns the WeightsRecord of the file.
Json LoadDinov2Weights(Dinov2Impl& net, const std::string& path);

// The frozen observer backbone: weights from `path` when non-empty, else a fixed seeded random
// init (the hub's init scheme) recorded as "random-init" with the seed. No gradients
// (requires_grad false), eval mode. Building it leaves the global CPU generator's state as it
// was, so runs with and without the observer draw the same random numbers elsewhere.
class FrozenDinov2 {
 public:
  FrozenDinov2(const std::string& weights_path, uint64_t seed, const Dinov2Options& o = {});

  // sRGB [N,3,H,W] in [0,1] -> tokens (ImageNet mean/std normalisation inside), no grad. The
  // input moves to the backbone's device; the tokens stay there.
  Dinov2Tokens Encode(const at::Tensor& srgb_nchw) const;

  // WeightsRecord or WeightsRecordRandomInit (core/weights.h).
  const Json& record() const { return record_; }
  const Dinov2& net() const { return net_; }
  void To(const at::Device& device);

 private:
  Dinov2 net_{nullptr};
  at::Device device_ = at::kCPU;
  Json record_;
};

// ImageNet statistics the DINOv2 eval transform normalises with (RGB).
extern const double kDinov2Mean[3];
extern const double kDinov2Std[3];

}  // namespace wsnerf
