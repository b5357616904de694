#include "networks/dinov2.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/safetensors.h"
#include "core/testing.h"
#include "core/weights.h"

namespace wsnerf {
namespace {

// A reduced model: keeps every test fast while exercising all code paths.
Dinov2Options Small(int depth = 2) {
  Dinov2Options o;
  o.embed_dim = 32;
  o.num_heads = 4;
  o.depth = depth;
  o.pretrain_grid = 4;
  return o;
}

// Fills every parameter with N(0, 0.5) so that no block is close to the identity (the random
// init's LayerScale 1e-5 would hide errors inside the blocks).
void Scramble(Dinov2Impl& net, uint64_t seed) {
  at::NoGradGuard no_grad;
  at::manual_seed(seed);
  for (at::Tensor& p : net.parameters()) p.copy_(at::randn(p.sizes()) * 0.5);
}

std::map<std::string, at::Tensor> StateDict(const Dinov2Impl& net) {
  std::map<std::string, at::Tensor> out;
  for (const auto& item : net.named_parameters()) out[item.key()] = item.value().detach().clone();
  return out;
}

// HF Dinov2Model names, written out by hand from convert_dinov2_to_hf.py
// (notes/architectures.md 3), independently of the loader's mapping.
std::map<std::string, at::Tensor> ToHfNames(const std::map<std::string, at::Tensor>& hub,
                                            int depth) {
  std::map<std::string, at::Tensor> hf;
  hf["embeddings.cls_token"] = hub.at("cls_token");
  hf["embeddings.mask_token"] = hub.at("mask_token");
  hf["embeddings.position_embeddings"] = hub.at("pos_embed");
  hf["embeddings.patch_embeddings.projection.weight"] = hub.at("patch_embed.proj.weight");
  hf["embeddings.patch_embeddings.projection.bias"] = hub.at("patch_embed.proj.bias");
  hf["layernorm.weight"] = hub.at("norm.weight");
  hf["layernorm.bias"] = hub.at("norm.bias");
  for (int i = 0; i < depth; ++i) {
    const std::string b = "blocks." + std::to_string(i) + ".";
    const std::string l = "encoder.layer." + std::to_string(i) + ".";
    for (const char* w : {"weight", "bias"}) {
      const std::vector<at::Tensor> qkv = hub.at(b + "attn.qkv." + w).chunk(3, 0);
      hf[l + "attention.attention.query." + w] = qkv[0].contiguous();
      hf[l + "attention.attention.key." + w] = qkv[1].contiguous();
      hf[l + "attention.attention.value." + w] = qkv[2].contiguous();
      hf[l + "attention.output.dense." + w] = hub.at(b + "attn.proj." + w);
      hf[l + "norm1." + w] = hub.at(b + "norm1." + w);
      hf[l + "norm2." + w] = hub.at(b + "norm2." + w);
      hf[l + "mlp.fc1." + w] = hub.at(b + "mlp.fc1." + w);
      hf[l + "mlp.fc2." + w] = hub.at(b + "mlp.fc2." + w);
    }
    hf[l + "layer_scale1.lambda1"] = hub.at(b + "ls1.gamma");
    hf[l + "layer_scale2.lambda1"] = hub.at(b + "ls2.gamma");
  }
  return hf;
}

// Keys's cubic convolution with A = -0.75 (PyTorch's bicubic).
double Cubic(double x) {
  const double a = -0.75;
  x = std::abs(x);
  if (x <= 1) return ((a + 2) * x - (a + 3)) * x * x + 1;
  if (x < 2) return ((a * x - 5 * a) * x + 8 * a) * x - 4 * a;
  return 0;
}

// [out, in] matrix of 1-D bicubic resampling, align_corners false, source coordinate
// (dst + 0.5) * inv_scale - 0.5, taps clamped to the border (PyTorch's upsample_bicubic2d).
at::Tensor BicubicMatrix(int64_t in, int64_t out, double inv_scale) {
  at::Tensor m = at::zeros({out, in}, at::kDouble);
  auto acc = m.accessor<double, 2>();
  for (int64_t i = 0; i < out; ++i) {
    const double src = (i + 0.5) * inv_scale - 0.5;
    const double f = std::floor(src);
    for (int j = -1; j <= 2; ++j) {
      const int64_t idx = std::clamp<int64_t>(static_cast<int64_t>(f) + j, 0, in - 1);
      acc[i][idx] += Cubic(src - (f + j));
    }
  }
  return m;
}

// The hub's interpolate_pos_encoding computed with the separable matrices above (double).
at::Tensor HandPositionEmbedding(const at::Tensor& pos_embed, int64_t m, int64_t gh, int64_t gw,
                                 double inv_scale_h, double inv_scale_w) {
  const int64_t d = pos_embed.size(2);
  const at::Tensor grid = pos_embed.slice(1, 1).reshape({m, m, d}).to(at::kDouble);  // [y, x, c]
  const at::Tensor wy = BicubicMatrix(m, gh, inv_scale_h), wx = BicubicMatrix(m, gw, inv_scale_w);
  // out[y, x, c] = sum_{i,j} wy[y, i] grid[i, j, c] wx[x, j]
  const at::Tensor out = at::einsum("yi,ijc,xj->yxc", {wy, grid, wx}).reshape({1, gh * gw, d});
  return at::cat({pos_embed.slice(1, 0, 1).to(at::kDouble), out}, 1);
}

// Measured margins go to the XML report (--gtest_output=xml) in a readable form.
std::string Sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

double MaxAbsDiff(const at::Tensor& a, const at::Tensor& b) {
  return (a.to(at::kDouble) - b.to(at::kDouble)).abs().max().item<double>();
}

template <typename F>
std::string FileErrorMessage(F&& f) {
  try {
    f();
  } catch (const FileError& e) {
    return e.what();
  }
  return "<no FileError>";
}

TEST(Dinov2Options, CheckRejectsBadValues) {
  EXPECT_NO_THROW(Dinov2Options().Check());
  Dinov2Options o;
  o.num_heads = 5;  // 384 % 5 != 0
  EXPECT_THROW(o.Check(), UserError);
  o = {};
  o.interpolate_offset = 1.0;  // would change the hub's output size
  EXPECT_THROW(o.Check(), UserError);
  o = {};
  o.layer_scale_init = 0;  // the hub would have no ls1/ls2 keys
  EXPECT_THROW(o.Check(), UserError);
  o = {};
  o.norm_eps = -1;
  EXPECT_THROW(o.Check(), UserError);
}

TEST(Dinov2, ViTS14ShapesKeysAndNonSquareInput) {
  at::manual_seed(1);
  Dinov2 net;
  // 175 tensors, 22,056,576 parameters: patch 226,176 + cls 384 + pos 1370*384 + mask 384 +
  // 12 blocks * 1,775,232 + final norm 768 (the torch-hub checkpoint's count).
  const auto params = net->named_parameters();
  EXPECT_EQ(params.size(), 175u);
  int64_t count = 0;
  for (const auto& p : params) count += p.value().numel();
  EXPECT_EQ(count, 22056576);
  EXPECT_EQ(params["pos_embed"].sizes(), (std::vector<int64_t>{1, 1370, 384}));
  EXPECT_EQ(params["patch_embed.proj.weight"].sizes(), (std::vector<int64_t>{384, 3, 14, 14}));
  EXPECT_EQ(params["blocks.11.attn.qkv.weight"].sizes(), (std::vector<int64_t>{1152, 384}));
  EXPECT_EQ(params["blocks.0.mlp.fc1.weight"].sizes(), (std::vector<int64_t>{1536, 384}));
  EXPECT_EQ(params["blocks.3.ls2.gamma"].sizes(), (std::vector<int64_t>{384}));
  EXPECT_TRUE(params.contains("norm.bias"));
  EXPECT_TRUE(params.contains("mask_token"));

  at::NoGradGuard no_grad;
  const Dinov2Tokens t = net->Forward(at::randn({2, 3, 112, 84}));  // 8 x 6 patches
  EXPECT_EQ(t.cls.sizes(), (std::vector<int64_t>{2, 384}));
  EXPECT_EQ(t.patches.sizes(), (std::vector<int64_t>{2, 48, 384}));
  EXPECT_TRUE(at::isfinite(t.patches).all().item<bool>());
  EXPECT_THROW(net->Forward(at::randn({1, 3, 112, 83})), UserError);
  EXPECT_THROW(net->Forward(at::randn({1, 3, 0, 14})), UserError);
  EXPECT_THROW(net->Forward(at::randn({1, 4, 14, 14})), UserError);
  EXPECT_THROW(net->Forward(at::randn({3, 14, 14})), UserError);
}

TEST(Dinov2, PositionEmbeddingMatchesHandBicubicWithOffset) {
  Dinov2Options o = Small(1);
  o.embed_dim = 8;
  o.num_heads = 2;
  o.pretrain_grid = 37;
  Dinov2 net(o);
  net->InitWeights(5);
  const at::Tensor pe = net->named_parameters()["pos_embed"];
  double worst = 0, offset_effect = 1e9;
  // Downsampling on a non-square grid, one side at the pretrain size (not an identity: the scale
  // is 37.1/37), and upsampling.
  for (auto [gh, gw] : std::vector<std::pair<int64_t, int64_t>>{{8, 6}, {37, 20}, {40, 45}}) {
    const at::Tensor got = net->PositionEmbedding(gh, gw);
    ASSERT_EQ(got.sizes(), (std::vector<int64_t>{1, 1 + gh * gw, 8}));
    const at::Tensor hub =
        HandPositionEmbedding(pe, 37, gh, gw, 37.0 / (gh + 0.1), 37.0 / (gw + 0.1));
    const at::Tensor sized = HandPositionEmbedding(pe, 37, gh, gw, 37.0 / gh, 37.0 / gw);
    worst = std::max(worst, MaxAbsDiff(got, hub));
    offset_effect = std::min(offset_effect, MaxAbsDiff(got, sized));
  }
  // Measured: worst 9.2e-8 (float32 kernel and float 1/scale vs double; values ~0.02), offset
  // effect >= 1.1e-2: the kernel uses the scale factors, not only the output size.
  RecordProperty("worst", Sci(worst));
  RecordProperty("offset_effect", Sci(offset_effect));
  EXPECT_LT(worst, 1e-6);
  EXPECT_GT(offset_effect, 1e-3);

  // interpolate_offset 0 is the hub's `size=` path (scale = in / out).
  o.interpolate_offset = 0;
  Dinov2 sized_net(o);
  sized_net->InitWeights(5);
  const at::Tensor got = sized_net->PositionEmbedding(8, 6);
  RecordProperty("sized",
                 Sci(MaxAbsDiff(got, HandPositionEmbedding(pe, 37, 8, 6, 37.0 / 8, 37.0 / 6))));
  EXPECT_LT(MaxAbsDiff(got, HandPositionEmbedding(pe, 37, 8, 6, 37.0 / 8, 37.0 / 6)), 1e-6);
}

TEST(Dinov2, PositionEmbeddingShortcutAtSquarePretrainGrid) {
  Dinov2Options o = Small(1);
  o.pretrain_grid = 5;
  Dinov2 net(o);
  net->InitWeights(6);
  const at::Tensor pe = net->named_parameters()["pos_embed"];
  // 70x70 pixels = the 5x5 pretrain grid: the hub returns pos_embed itself ...
  EXPECT_TRUE(at::equal(net->PositionEmbedding(5, 5), pe));
  // ... where resampling with the offset scales would not be the identity (measured 7.9e-3).
  RecordProperty("identity_gap",
                 Sci(MaxAbsDiff(pe, HandPositionEmbedding(pe, 5, 5, 5, 5 / 5.1, 5 / 5.1))));
  EXPECT_GT(MaxAbsDiff(pe, HandPositionEmbedding(pe, 5, 5, 5, 5 / 5.1, 5 / 5.1)), 1e-3);
}

// Independent forward of a depth-1 model from its tensors: unfold patches, per-head loops,
// explicit LayerNorm and erf GELU.
at::Tensor HandForward(Dinov2Impl& net, const at::Tensor& image) {
  auto sd = StateDict(net);
  const Dinov2Options& o = net.options();
  const int64_t d = o.embed_dim, p = o.patch_size, heads = o.num_heads, hd = d / heads;
  const int64_t gh = image.size(2) / p, gw = image.size(3) / p;
  const auto layer_norm = [&](const at::Tensor& x, const std::string& name) {
    const at::Tensor mu = x.mean(-1, true);
    const at::Tensor var = (x - mu).pow(2).mean(-1, true);
    return (x - mu) / at::sqrt(var + o.norm_eps) * sd[name + ".weight"] + sd[name + ".bias"];
  };
  const auto linear = [&](const at::Tensor& x, const std::string& name) {
    return at::matmul(x, sd[name + ".weight"].t()) + sd[name + ".bias"];
  };
  // Patch (y, x) covers rows y*p.., cols x*p..; flattened in (c, ky, kx) order like the conv
  // weight.
  std::vector<at::Tensor> tokens = {sd["cls_token"].reshape({1, d})};
  for (int64_t y = 0; y < gh; ++y)
    for (int64_t x = 0; x < gw; ++x) {
      const at::Tensor patch = image[0].slice(1, y * p, (y + 1) * p).slice(2, x * p, (x + 1) * p);
      const at::Tensor kernel = sd["patch_embed.proj.weight"].reshape({d, -1});
      tokens.push_back(at::matmul(patch.reshape({1, -1}), kernel.t()) +
                       sd["patch_embed.proj.bias"]);
    }
  at::Tensor x = at::cat(tokens, 0) + net.PositionEmbedding(gh, gw)[0];  // [T, D]
  const at::Tensor h = layer_norm(x, "blocks.0.norm1");
  const at::Tensor qkv = linear(h, "blocks.0.attn.qkv");  // [T, 3D]
  std::vector<at::Tensor> head_out;
  for (int64_t k = 0; k < heads; ++k) {
    const at::Tensor q = qkv.slice(1, k * hd, (k + 1) * hd);
    const at::Tensor kk = qkv.slice(1, d + k * hd, d + (k + 1) * hd);
    const at::Tensor v = qkv.slice(1, 2 * d + k * hd, 2 * d + (k + 1) * hd);
    head_out.push_back(
        at::matmul(at::softmax(at::matmul(q, kk.t()) / std::sqrt(double(hd)), 1), v));
  }
  x = x + linear(at::cat(head_out, 1), "blocks.0.attn.proj") * sd["blocks.0.ls1.gamma"];
  const at::Tensor f = linear(layer_norm(x, "blocks.0.norm2"), "blocks.0.mlp.fc1");
  const at::Tensor g = 0.5 * f * (1 + at::erf(f / std::sqrt(2.0)));
  x = x + linear(g, "blocks.0.mlp.fc2") * sd["blocks.0.ls2.gamma"];
  return layer_norm(x, "norm");
}

TEST(Dinov2, ForwardMatchesHandComputation) {
  Dinov2Options o = Small(1);
  o.embed_dim = 12;
  o.num_heads = 3;
  o.pretrain_grid = 3;
  Dinov2 net(o);
  Scramble(*net, 7);
  at::NoGradGuard no_grad;
  const at::Tensor image = at::randn({1, 3, 28, 42});  // 2 x 3 patches
  const Dinov2Tokens t = net->Forward(image);
  const at::Tensor expected = HandForward(*net, image);
  // Measured 8.3e-7 (float32 summation order; LayerNorm outputs are O(1)).
  RecordProperty("hand_cls", Sci(MaxAbsDiff(t.cls[0], expected[0])));
  RecordProperty("hand_patches", Sci(MaxAbsDiff(t.patches[0], expected.slice(0, 1))));
  EXPECT_LT(MaxAbsDiff(t.cls[0], expected[0]), 1e-5);
  EXPECT_LT(MaxAbsDiff(t.patches[0], expected.slice(0, 1)), 1e-5);
}

TEST(Dinov2Weights, HubAndHfKeyNamesLoadIdentically) {
  const std::string dir = testing::MakeTempDir("dinov2_keys");
  const Dinov2Options o = Small(2);
  Dinov2 source(o);
  Scramble(*source, 8);
  const auto hub = StateDict(*source);
  WriteSafetensors(dir + "/hub.safetensors", hub);
  auto hf = ToHfNames(hub, o.depth);
  // qkv weight and bias each split in three: +4 per block (ViT-S/14: 175 -> 223 tensors).
  ASSERT_EQ(hf.size(), hub.size() + 4 * o.depth);
  WriteSafetensors(dir + "/hf.safetensors", hf);
  hf.erase("embeddings.mask_token");  // HF models built with use_mask_token false
  WriteSafetensors(dir + "/hf_nomask.safetensors", hf);

  Dinov2 from_hub(o), from_hf(o), from_hf_nomask(o);
  const Json record = LoadDinov2Weights(*from_hub, dir + "/hub.safetensors");
  LoadDinov2Weights(*from_hf, dir + "/hf.safetensors");
  LoadDinov2Weights(*from_hf_nomask, dir + "/hf_nomask.safetensors");
  EXPECT_EQ(record, WeightsRecord(dir + "/hub.safetensors"));

  at::NoGradGuard no_grad;
  const at::Tensor image = at::randn({2, 3, 56, 42});
  const Dinov2Tokens ref = source->Forward(image);
  for (Dinov2* net : {&from_hub, &from_hf, &from_hf_nomask}) {
    const Dinov2Tokens t = (*net)->Forward(image);
    EXPECT_TRUE(at::equal(t.cls, ref.cls));
    EXPECT_TRUE(at::equal(t.patches, ref.patches));
  }
}

TEST(Dinov2Weights, RefusesBadFiles) {
  const std::string dir = testing::MakeTempDir("dinov2_bad");
  const Dinov2Options o = Small(2);
  Dinov2 source(o);
  Scramble(*source, 9);
  const auto good = StateDict(*source);
  Dinov2 target(o);
  target->InitWeights(1);
  const auto before = StateDict(*target);

  struct Case {
    std::string name, key;
    std::map<std::string, at::Tensor> tensors;
  };
  std::vector<Case> cases;
  auto missing = good;
  missing.erase("blocks.1.ls2.gamma");
  cases.push_back({"missing", "blocks.1.ls2.gamma", missing});
  auto extra = good;
  extra["blocks.2.norm1.weight"] = at::ones({32});  // a depth-3 checkpoint
  cases.push_back({"extra", "blocks.2.norm1.weight", extra});
  auto shape = good;
  shape["pos_embed"] = at::zeros({1, 26, 32});  // a 5x5 pretrain grid
  cases.push_back({"shape", "pos_embed", shape});
  auto nan = good;
  nan["blocks.0.attn.qkv.weight"] = nan["blocks.0.attn.qkv.weight"].clone();
  nan["blocks.0.attn.qkv.weight"][3][4] = NAN;
  cases.push_back({"nan", "blocks.0.attn.qkv.weight", nan});
  auto integer = good;
  integer["norm.bias"] = at::zeros({32}, at::kInt);
  cases.push_back({"dtype", "norm.bias", integer});
  auto hf = ToHfNames(good, o.depth);
  hf.erase("encoder.layer.1.attention.attention.key.bias");
  cases.push_back({"hf_missing", "encoder.layer.1.attention.attention.key.bias", hf});
  auto mixed = good;
  mixed["embeddings.cls_token"] = good.at("cls_token");
  cases.push_back({"mixed", "torch-hub and HF", mixed});
  cases.push_back({"foreign", "no DINOv2 key names", {{"intro.weight", at::zeros({4, 3, 3, 3})}}});

  for (const Case& c : cases) {
    const std::string path = dir + "/" + c.name + ".safetensors";
    WriteSafetensors(path, c.tensors);
    const std::string msg = FileErrorMessage([&] { LoadDinov2Weights(*target, path); });
    EXPECT_NE(msg.find(path), std::string::npos) << c.name << ": " << msg;
    EXPECT_NE(msg.find(c.key), std::string::npos) << c.name << ": " << msg;
  }
  // Refused files leave the module untouched.
  for (const auto& [key, value] : StateDict(*target))
    EXPECT_TRUE(at::equal(value, before.at(key))) << key;
  EXPECT_THROW(LoadDinov2Weights(*target, dir + "/absent.safetensors"), UserError);
}

TEST(FrozenDinov2, RandomInitIsSeededRecordedAndFollowsTheHubScheme) {
  const Dinov2Options o = Small(2);
  at::manual_seed(123);
  const at::Tensor expected_next = at::rand({4});
  at::manual_seed(123);
  FrozenDinov2 a("", 3, o);
  // Building the observer leaves the global random stream where it was.
  EXPECT_TRUE(at::equal(at::rand({4}), expected_next));
  FrozenDinov2 b("", 3, o), c("", 4, o);
  EXPECT_EQ(a.record(), WeightsRecordRandomInit(3));
  EXPECT_EQ(c.record(), WeightsRecordRandomInit(4));
  const auto sa = StateDict(*a.net()), sb = StateDict(*b.net()), sc = StateDict(*c.net());
  for (const auto& [key, value] : sa) EXPECT_TRUE(at::equal(value, sb.at(key))) << key;
  EXPECT_FALSE(at::equal(sa.at("pos_embed"), sc.at("pos_embed")));

  // The scheme: trunc_normal(.02) for pos_embed and Linear weights (measured std 0.0197 and
  // 0.0199; the tolerances are ~4 and ~3 standard errors of the sample std),
  // zero biases, LayerNorm (1, 0), LayerScale layer_scale_init, cls ~1e-6, conv U(+-1/sqrt(588)).
  const at::Tensor fc1 = sa.at("blocks.1.mlp.fc1.weight");  // 128 x 32 values
  RecordProperty("fc1_std", Sci(fc1.std().item<double>()));
  RecordProperty("pos_std", Sci(sa.at("pos_embed").std().item<double>()));
  EXPECT_NEAR(fc1.std().item<double>(), 0.02, 0.02 * 0.05);
  EXPECT_NEAR(sa.at("pos_embed").std().item<double>(), 0.02, 0.02 * 0.1);  // 17 x 32 values
  EXPECT_EQ(sa.at("blocks.0.attn.qkv.bias").abs().max().item<float>(), 0.f);
  EXPECT_TRUE(at::equal(sa.at("blocks.0.norm2.weight"), at::ones({32})));
  EXPECT_TRUE(at::allclose(sa.at("blocks.1.ls1.gamma"), at::full({32}, 1e-5)));
  EXPECT_LT(sa.at("cls_token").abs().max().item<double>(), 1e-5);
  const at::Tensor conv = sa.at("patch_embed.proj.weight");
  EXPECT_LE(conv.abs().max().item<double>(), 1.0 / std::sqrt(588.0));
  EXPECT_GT(conv.abs().max().item<double>(), 0.9 / std::sqrt(588.0));
  EXPECT_TRUE(at::equal(sa.at("mask_token"), at::zeros({1, 32})));
}

TEST(FrozenDinov2, FrozenNoGradAndImageNetNormalisation) {
  const std::string dir = testing::MakeTempDir("dinov2_frozen");
  const Dinov2Options o = Small(2);
  Dinov2 source(o);
  Scramble(*source, 10);
  WriteSafetensors(dir + "/w.safetensors", StateDict(*source));
  FrozenDinov2 frozen(dir + "/w.safetensors", 0, o);
  EXPECT_EQ(frozen.record(), WeightsRecord(dir + "/w.safetensors"));
  EXPECT_FALSE(frozen.net()->is_training());
  for (const at::Tensor& p : frozen.net()->parameters()) EXPECT_FALSE(p.requires_grad());

  const at::Tensor srgb = at::rand({2, 3, 42, 28}).requires_grad_(true);
  const Dinov2Tokens t = frozen.Encode(srgb);
  EXPECT_FALSE(t.cls.requires_grad());
  EXPECT_FALSE(t.patches.requires_grad());
  EXPECT_EQ(t.patches.sizes(), (std::vector<int64_t>{2, 6, 32}));
  // Mean/std by hand, channel by channel: red (x - 0.485) / 0.229 etc.
  at::NoGradGuard no_grad;
  at::Tensor normalised = srgb.detach().clone();
  for (int n = 0; n < 2; ++n)
    for (int ch = 0; ch < 3; ++ch)
      normalised[n][ch] = (normalised[n][ch] - kDinov2Mean[ch]) / kDinov2Std[ch];
  const Dinov2Tokens ref = source->Forward(normalised);
  // Measured 0 (the same float32 operations); 1e-6 leaves room for a fused normalisation.
  RecordProperty("norm_cls", Sci(MaxAbsDiff(t.cls, ref.cls)));
  RecordProperty("norm_patches", Sci(MaxAbsDiff(t.patches, ref.patches)));
  EXPECT_LT(MaxAbsDiff(t.cls, ref.cls), 1e-6);
  EXPECT_LT(MaxAbsDiff(t.patches, ref.patches), 1e-6);
}

// Timing of the full ViT-S/14 at the observer's default crop (not a check; run with
// --gtest_also_run_disabled_tests --gtest_filter='*ForwardTime*').
TEST(Dinov2, DISABLED_ForwardTimeViTS14At112) {
  const auto c0 = std::chrono::steady_clock::now();
  FrozenDinov2 frozen("", 0);
  std::printf(
      "FrozenDinov2 random-init construction: %.0f ms\n",
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - c0).count());
  const at::Tensor x = at::rand({1, 3, 112, 112});
  const int saved = at::get_num_threads();
  for (int threads : {1, 2}) {
    at::set_num_threads(threads);
    for (int i = 0; i < 3; ++i) frozen.Encode(x);  // warm-up
    std::vector<double> ms;
    for (int i = 0; i < 15; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      frozen.Encode(x);
      ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(ms.begin(), ms.end());
    std::printf("ViT-S/14 112x112 forward, %d thread(s): median %.1f ms (min %.1f, max %.1f)\n",
                threads, ms[ms.size() / 2], ms.front(), ms.back());
  }
  at::set_num_threads(saved);
}

}  // namespace
}  // namespace wsnerf
