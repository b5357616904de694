#include "networks/dinov2.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/nn/modules/linear.h>

#include <cmath>
#include <map>
#include <set>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/safetensors.h"
#include "core/weights.h"

namespace wsnerf {

const double kDinov2Mean[3] = {0.485, 0.456, 0.406};
const double kDinov2Std[3] = {0.229, 0.224, 0.225};

namespace {

// LayerScale: x * gamma (parameter "gamma" as the hub's dinov2/layers/layer_scale.py).
class LayerScaleImpl : public torch::nn::Module {
 public:
  LayerScaleImpl(int dim, double init_value) {
    gamma = register_parameter("gamma", at::full({dim}, init_value));
  }
  at::Tensor forward(const at::Tensor& x) { return x * gamma; }
  at::Tensor gamma;
};

// One pre-norm block with the hub's submodule names (attn.qkv, attn.proj, mlp.fc1, mlp.fc2).
class BlockImpl : public torch::nn::Module {
 public:
  explicit BlockImpl(const Dinov2Options& o) : num_heads_(o.num_heads) {
    const int d = o.embed_dim;
    const int hidden = static_cast<int>(d * o.mlp_ratio);
    const auto ln = torch::nn::LayerNormOptions({d}).eps(o.norm_eps);
    norm1_ = register_module("norm1", torch::nn::LayerNorm(ln));
    auto attn = register_module("attn", std::make_shared<torch::nn::Module>());
    qkv_ = attn->register_module("qkv", torch::nn::Linear(d, 3 * d));
    proj_ = attn->register_module("proj", torch::nn::Linear(d, d));
    ls1_ = register_module("ls1", std::make_shared<LayerScaleImpl>(d, o.layer_scale_init));
    norm2_ = register_module("norm2", torch::nn::LayerNorm(ln));
    auto mlp = register_module("mlp", std::make_shared<torch::nn::Module>());
    fc1_ = mlp->register_module("fc1", torch::nn::Linear(d, hidden));
    fc2_ = mlp->register_module("fc2", torch::nn::Linear(hidden, d));
    ls2_ = register_module("ls2", std::make_shared<LayerScaleImpl>(d, o.layer_scale_init));
  }

  at::Tensor forward(at::Tensor x) {
    x = x + ls1_->forward(Attention(norm1_->forward(x)));
    // nn.GELU in the hub: the exact (erf) form.
    return x + ls2_->forward(fc2_->forward(at::gelu(fc1_->forward(norm2_->forward(x)))));
  }

 private:
  // qkv rows are [q | k | v], each split into heads of C / heads consecutive rows (the hub's
  // reshape(B, N, 3, heads, C / heads)); softmax(q k^T / sqrt(head_dim)) v as SDPA.
  at::Tensor Attention(const at::Tensor& x) {
    const int64_t b = x.size(0), n = x.size(1), c = x.size(2);
    const int64_t head_dim = c / num_heads_;
    const at::Tensor qkv =
        qkv_->forward(x).reshape({b, n, 3, num_heads_, head_dim}).permute({2, 0, 3, 1, 4});
    const at::Tensor q = qkv[0] * (1.0 / std::sqrt(static_cast<double>(head_dim)));
    const at::Tensor attn = at::softmax(at::matmul(q, qkv[1].transpose(-2, -1)), -1);
    const at::Tensor out = at::matmul(attn, qkv[2]).transpose(1, 2).reshape({b, n, c});
    return proj_->forward(out);
  }

  int num_heads_;
  torch::nn::LayerNorm norm1_{nullptr}, norm2_{nullptr};
  torch::nn::Linear qkv_{nullptr}, proj_{nullptr}, fc1_{nullptr}, fc2_{nullptr};
  std::shared_ptr<LayerScaleImpl> ls1_, ls2_;
};

// torch.nn.init.trunc_normal_(mean 0, std, a=-2, b=2) as the hub calls it: the bounds are
// absolute, 100 standard deviations away for std .02, so the distribution is the normal one
// (the clamp never acts). Sampled with normal_, which is ~10x faster than the inverse-CDF
// (erfinv) route for ViT-S's 21M weights.
at::Tensor TruncNormal(at::IntArrayRef shape, double std, at::Generator& gen) {
  WSNERF_CHECK(std <= 0.1, "TruncNormal assumes bounds far in the tails, got std ", std);
  return at::empty(shape, at::kFloat).normal_(0.0, std, gen).clamp_(-2.0, 2.0);
}

bool StartsWith(const std::string& s, const std::string& prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

// Where an HF Dinov2Model tensor lives for one of our (hub) parameter names; qkv has three
// sources (query, key, value) concatenated along rows.
std::vector<std::string> HfKeys(const std::string& hub) {
  static const std::map<std::string, std::string> kTop = {
      {"cls_token", "embeddings.cls_token"},
      {"pos_embed", "embeddings.position_embeddings"},
      {"mask_token", "embeddings.mask_token"},
      {"patch_embed.proj.weight", "embeddings.patch_embeddings.projection.weight"},
      {"patch_embed.proj.bias", "embeddings.patch_embeddings.projection.bias"},
      {"norm.weight", "layernorm.weight"},
      {"norm.bias", "layernorm.bias"},
  };
  if (auto it = kTop.find(hub); it != kTop.end()) return {it->second};
  // blocks.<i>.<rest>
  WSNERF_CHECK(StartsWith(hub, "blocks."), "unexpected parameter ", hub);
  const size_t dot = hub.find('.', 7);
  const std::string layer = "encoder.layer." + hub.substr(7, dot - 7) + ".";
  const std::string rest = hub.substr(dot + 1);
  static const std::map<std::string, std::string> kBlock = {
      {"attn.proj.weight", "attention.output.dense.weight"},
      {"attn.proj.bias", "attention.output.dense.bias"},
      {"ls1.gamma", "layer_scale1.lambda1"},
      {"ls2.gamma", "layer_scale2.lambda1"},
  };
  if (auto it = kBlock.find(rest); it != kBlock.end()) return {layer + it->second};
  if (StartsWith(rest, "attn.qkv.")) {
    const std::string what = rest.substr(9);  // weight | bias
    return {layer + "attention.attention.query." + what, layer + "attention.attention.key." + what,
            layer + "attention.attention.value." + what};
  }
  return {layer + rest};  // norm1.*, norm2.*, mlp.fc1.*, mlp.fc2.* keep their names
}

enum class KeyScheme { kHub, kHf };

KeyScheme DetectScheme(const SafetensorsFile& file, const std::string& path) {
  bool hub = false, hf = false;
  for (const auto& [key, tensor] : file.tensors) {
    if (StartsWith(key, "embeddings.") || StartsWith(key, "encoder.layer.") ||
        StartsWith(key, "layernorm."))
      hf = true;
    if (key == "pos_embed" || key == "cls_token" || StartsWith(key, "blocks.") ||
        StartsWith(key, "patch_embed."))
      hub = true;
  }
  WSNERF_FILE_CHECK(!(hub && hf), path, "mixes torch-hub and HF DINOv2 key names");
  WSNERF_FILE_CHECK(hub || hf, path,
                    "no DINOv2 key names found (expected torch-hub 'pos_embed', 'blocks.N.*' or "
                    "HF 'embeddings.*', 'encoder.layer.N.*'; see tools/export_weights.py)");
  return hub ? KeyScheme::kHub : KeyScheme::kHf;
}

}  // namespace

void Dinov2Options::Check() const {
  WSNERF_USER_CHECK(embed_dim >= 1 && embed_dim <= 8192,
                    "dinov2.embed_dim must be in [1, 8192], got ", embed_dim);
  WSNERF_USER_CHECK(num_heads >= 1 && embed_dim % num_heads == 0,
                    "dinov2.num_heads must be >= 1 and divide embed_dim (", embed_dim, "), got ",
                    num_heads);
  WSNERF_USER_CHECK(depth >= 1 && depth <= 64, "dinov2.depth must be in [1, 64], got ", depth);
  WSNERF_USER_CHECK(patch_size >= 1 && patch_size <= 256,
                    "dinov2.patch_size must be in [1, 256], got ", patch_size);
  WSNERF_USER_CHECK(std::isfinite(mlp_ratio) && mlp_ratio > 0 && embed_dim * mlp_ratio >= 1 &&
                        embed_dim * mlp_ratio <= 65536,
                    "dinov2.mlp_ratio must be > 0 with embed_dim * mlp_ratio in [1, 65536], got ",
                    mlp_ratio);
  WSNERF_USER_CHECK(pretrain_grid >= 1 && pretrain_grid <= 1024,
                    "dinov2.pretrain_grid must be in [1, 1024], got ", pretrain_grid);
  WSNERF_USER_CHECK(std::isfinite(layer_scale_init) && layer_scale_init > 0,
                    "dinov2.layer_scale_init must be finite and > 0, got ", layer_scale_init);
  WSNERF_USER_CHECK(std::isfinite(norm_eps) && norm_eps > 0, "dinov2.norm_eps must be > 0, got ",
                    norm_eps);
  // The hub's output size is floor(grid + offset): an offset of 1 or more would change it.
  WSNERF_USER_CHECK(
      std::isfinite(interpolate_offset) && interpolate_offset >= 0 && interpolate_offset < 1,
      "dinov2.interpolate_offset must be in [0, 1), got ", interpolate_offset);
}

Dinov2Impl::Dinov2Impl(const Dinov2Options& options) : options_(options) {
  Build();
  at::Generator global = at::detail::getDefaultCPUGenerator();
  InitWeightsFrom(global);
}

Dinov2Impl::Dinov2Impl(const Dinov2Options& options, uint64_t seed) : options_(options) {
  Build();
  InitWeights(seed);
}

void Dinov2Impl::Build() {
  options_.Check();
  const int d = options_.embed_dim, p = options_.patch_size, m = options_.pretrain_grid;
  auto patch_embed = register_module("patch_embed", std::make_shared<torch::nn::Module>());
  patch_proj_ = patch_embed->register_module(
      "proj", torch::nn::Conv2d(torch::nn::Conv2dOptions(3, d, p).stride(p)));
  cls_token_ = register_parameter("cls_token", at::zeros({1, 1, d}));
  pos_embed_ = register_parameter("pos_embed", at::zeros({1, int64_t{m} * m + 1, d}));
  mask_token_ = register_parameter("mask_token", at::zeros({1, d}));
  blocks_ = register_module("blocks", torch::nn::ModuleList());
  for (int i = 0; i < options_.depth; ++i)
    blocks_->push_back(std::make_shared<BlockImpl>(options_));
  norm_ = register_module(
      "norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d}).eps(options_.norm_eps)));
}

void Dinov2Impl::InitWeights(uint64_t seed) {
  at::Generator gen = at::detail::createCPUGenerator(seed);
  InitWeightsFrom(gen);
}

void Dinov2Impl::InitWeightsFrom(at::Generator& gen) {
  at::NoGradGuard no_grad;
  // Values are drawn on the CPU and copied, so the result does not depend on the device.
  const auto set = [](at::Tensor& param, const at::Tensor& value) { param.copy_(value); };
  set(pos_embed_, TruncNormal(pos_embed_.sizes(), 0.02, gen));
  set(cls_token_, at::empty(cls_token_.sizes(), at::kFloat).normal_(0.0, 1e-6, gen));
  mask_token_.zero_();
  for (const std::shared_ptr<torch::nn::Module>& module : modules(/*include_self=*/false)) {
    if (auto* linear = module->as<torch::nn::Linear>()) {
      set(linear->weight, TruncNormal(linear->weight.sizes(), 0.02, gen));
      linear->bias.zero_();
    } else if (auto* ln = module->as<torch::nn::LayerNorm>()) {
      ln->weight.fill_(1.0);
      ln->bias.zero_();
    } else if (auto* ls = module->as<LayerScaleImpl>()) {
      ls->gamma.fill_(options_.layer_scale_init);
    }
  }
  // The hub leaves the patch conv at PyTorch's default, kaiming_uniform(a = sqrt 5), which is
  // U(+-1/sqrt(fan_in)) for the weight and the bias alike.
  const double bound = 1.0 / std::sqrt(3.0 * options_.patch_size * options_.patch_size);
  set(patch_proj_->weight,
      at::empty(patch_proj_->weight.sizes(), at::kFloat).uniform_(-bound, bound, gen));
  set(patch_proj_->bias,
      at::empty(patch_proj_->bias.sizes(), at::kFloat).uniform_(-bound, bound, gen));
}

at::Tensor Dinov2Impl::PositionEmbedding(int64_t grid_h, int64_t grid_w) const {
  WSNERF_USER_CHECK(grid_h >= 1 && grid_w >= 1, "dinov2: patch grid must be at least 1x1, got ",
                    grid_h, "x", grid_w);
  const int64_t m = options_.pretrain_grid, d = options_.embed_dim;
  const at::Tensor pe = pos_embed_.to(at::kFloat);
  // The hub's shortcut: `npatch == N and w == h` (square image with the pretrain grid).
  if (grid_h * grid_w == m * m && grid_h == grid_w) return pe;
  const at::Tensor grid = pe.slice(1, 1).reshape({1, m, m, d}).permute({0, 3, 1, 2});
  at::Tensor patch;
  if (options_.interpolate_offset > 0) {
    // F.interpolate(scale_factor=(sx, sy)) sets the size floor(M * s) = grid and passes the
    // scales on: the kernel samples at (dst + 0.5) / s - 0.5, so the offset moves the samples.
    const double off = options_.interpolate_offset;
    patch = at::upsample_bicubic2d(grid, {grid_h, grid_w}, /*align_corners=*/false,
                                   (grid_h + off) / static_cast<double>(m),
                                   (grid_w + off) / static_cast<double>(m));
  } else {
    patch = at::upsample_bicubic2d(grid, {grid_h, grid_w}, /*align_corners=*/false);
  }
  patch = patch.permute({0, 2, 3, 1}).reshape({1, grid_h * grid_w, d});
  return at::cat({pe.slice(1, 0, 1), patch}, 1);
}

Dinov2Tokens Dinov2Impl::Forward(const at::Tensor& images) {
  const int64_t p = options_.patch_size;
  WSNERF_USER_CHECK(
      images.defined() && images.dim() == 4 && images.size(1) == 3 && images.size(0) >= 1,
      "dinov2: images must be [N,3,H,W] with N >= 1, got ",
      images.defined() ? images.sizes() : at::IntArrayRef{});
  WSNERF_USER_CHECK(at::isFloatingType(images.scalar_type()),
                    "dinov2: images must be floating point, got ", images.scalar_type());
  const int64_t h = images.size(2), w = images.size(3);
  WSNERF_USER_CHECK(h >= p && w >= p && h % p == 0 && w % p == 0,
                    "dinov2: image height and width must be positive multiples of the patch size ",
                    p, ", got ", h, "x", w);
  const int64_t n = images.size(0);
  at::Tensor x = patch_proj_->forward(images.to(pos_embed_.scalar_type()));  // [N, D, h/p, w/p]
  x = x.flatten(2).transpose(1, 2);
  x = at::cat({cls_token_.expand({n, -1, -1}), x}, 1);
  x = x + PositionEmbedding(h / p, w / p).to(x.scalar_type());
  for (const auto& block : *blocks_) x = block->as<BlockImpl>()->forward(x);
  x = norm_->forward(x);
  return {x.select(1, 0), x.slice(1, 1)};
}

Json LoadDinov2Weights(Dinov2Impl& net, const std::string& path) {
  const SafetensorsFile file = ReadSafetensors(path);
  const KeyScheme scheme = DetectScheme(file, path);
  const char* scheme_name = scheme == KeyScheme::kHub ? "torch-hub" : "HF";
  const Dinov2Options& o = net.options();
  std::set<std::string> used;
  // One file tensor, checked; the message says what the module expects.
  const auto take = [&](const std::string& key, const std::vector<int64_t>& shape) -> at::Tensor {
    auto it = file.tensors.find(key);
    WSNERF_FILE_CHECK(it != file.tensors.end(), path, "missing tensor '", key, "' (", scheme_name,
                      " key names; model depth ", o.depth, ", embed_dim ", o.embed_dim, ")");
    const at::Tensor& t = it->second;
    WSNERF_FILE_CHECK(at::isFloatingType(t.scalar_type()), path, "tensor '", key, "' has dtype ",
                      t.scalar_type(), ", expected a floating-point type");
    WSNERF_FILE_CHECK(t.sizes() == at::IntArrayRef(shape), path, "tensor '", key, "' has shape ",
                      t.sizes(), ", expected ", at::IntArrayRef(shape));
    WSNERF_FILE_CHECK(at::isfinite(t).all().item<bool>(), path, "tensor '", key,
                      "' has non-finite values");
    used.insert(key);
    return t.to(at::kFloat);
  };
  // Stage every value before touching the module so that a refused file leaves it unchanged.
  std::vector<std::pair<at::Tensor, at::Tensor>> staged;  // (parameter, value)
  for (auto& item : net.named_parameters()) {
    const std::string& name = item.key();
    at::Tensor& param = item.value();
    const std::vector<int64_t> shape = param.sizes().vec();
    const std::vector<std::string> keys =
        scheme == KeyScheme::kHub ? std::vector<std::string>{name} : HfKeys(name);
    if (name == "mask_token" && !file.Has(keys[0])) continue;  // unused at inference
    at::Tensor value;
    if (keys.size() == 1) {
      value = take(keys[0], shape);
    } else {
      std::vector<int64_t> part = shape;
      part[0] /= static_cast<int64_t>(keys.size());
      std::vector<at::Tensor> parts;
      for (const std::string& key : keys) parts.push_back(take(key, part));
      value = at::cat(parts, 0);
    }
    staged.emplace_back(param, value);
  }
  std::vector<std::string> extra;
  for (const auto& [key, tensor] : file.tensors)
    if (!used.count(key)) extra.push_back(key);
  if (!extra.empty()) {
    std::string list;
    for (size_t i = 0; i < extra.size() && i < 5; ++i) list += (i ? ", '" : "'") + extra[i] + "'";
    if (extra.size() > 5) list += ", ...";
    throw FileError(path, internal::StrCat(extra.size(), " unexpected tensor(s) ", list,
                                           " for DINOv2 with depth ", o.depth, " (", scheme_name,
                                           " key names)"));
  }
  at::NoGradGuard no_grad;
  for (auto& [param, value] : staged) param.copy_(value);
  // WeightsRecord's form, hashing the bytes that were actually loaded.
  return Json{{"file", path}, {"sha256", file.sha256}};
}

FrozenDinov2::FrozenDinov2(const std::string& weights_path, uint64_t seed, const Dinov2Options& o) {
  {
    // libtorch modules draw their default init from the global generator; put it back.
    at::Generator global = at::detail::getDefaultCPUGenerator();
    const at::Tensor state = global.get_state();
    net_ = Dinov2(o, seed);
    global.set_state(state);
  }
  record_ =
      weights_path.empty() ? WeightsRecordRandomInit(seed) : LoadDinov2Weights(*net_, weights_path);
  for (at::Tensor& param : net_->parameters()) param.requires_grad_(false);
  net_->eval();
}

void FrozenDinov2::To(const at::Device& device) {
  net_->to(device);
  device_ = device;
}

Dinov2Tokens FrozenDinov2::Encode(const at::Tensor& srgb_nchw) const {
  WSNERF_USER_CHECK(srgb_nchw.defined() && srgb_nchw.dim() == 4 && srgb_nchw.size(1) == 3,
                    "dinov2: images must be sRGB [N,3,H,W], got ",
                    srgb_nchw.defined() ? srgb_nchw.sizes() : at::IntArrayRef{});
  at::NoGradGuard no_grad;
  const auto options = at::TensorOptions().dtype(at::kFloat).device(device_);
  const at::Tensor mean =
      at::tensor(at::ArrayRef<double>(kDinov2Mean, 3), options).view({1, 3, 1, 1});
  const at::Tensor std =
      at::tensor(at::ArrayRef<double>(kDinov2Std, 3), options).view({1, 3, 1, 1});
  const at::Tensor x = (srgb_nchw.to(options) - mean) / std;
  return net_.ptr()->Forward(x);
}

}  // namespace wsnerf
