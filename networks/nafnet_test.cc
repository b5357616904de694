#include "networks/nafnet.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "core/error.h"
#include "core/safetensors.h"
#include "core/sha256.h"
#include "core/testing.h"

namespace wsnerf {
namespace {

NafNetOptions SmallOptions(int in_channels) {
  NafNetOptions o;
  o.in_channels = in_channels;
  o.width = 4;
  o.middle_blocks = 1;
  o.encoder_blocks = {1, 2};
  o.decoder_blocks = {1, 1};
  return o;
}

// beta/gamma start at zero (the blocks are the identity at init), so to exercise every block
// the tests give them random values.
bool EndsWith(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

void RandomizeScales(NafNetImpl& net, double scale = 0.5) {
  at::NoGradGuard no_grad;
  for (auto& item : net.named_parameters()) {
    if (EndsWith(item.key(), "beta") || EndsWith(item.key(), "gamma")) {
      item.value().uniform_(-scale, scale);
    }
  }
}

int64_t CountParameters(const std::vector<std::pair<std::string, std::vector<int64_t>>>& list) {
  int64_t n = 0;
  for (const auto& [name, shape] : list) {
    int64_t k = 1;
    for (int64_t s : shape) k *= s;
    n += k;
  }
  return n;
}

TEST(NafNet, ShapesAtOddSizesBothForms) {
  at::manual_seed(0);
  for (int in : {3, 6}) {
    NafNet net(SmallOptions(in));
    RandomizeScales(*net);
    // 2 levels: padded to a multiple of 4; 13x21 -> 16x24 inside, cropped back.
    const at::Tensor x = at::rand({2, in, 13, 21});
    const at::Tensor y = net->forward(x);
    EXPECT_EQ(y.sizes(), (std::vector<int64_t>{2, 3, 13, 21}));
    // Official padding: zeros on the right and bottom; the network sees the padded image.
    const at::Tensor padded = at::constant_pad_nd(x, {0, 3, 0, 3}, 0.0);
    const at::Tensor y_padded = net->forward(padded).slice(2, 0, 13).slice(3, 0, 21);
    EXPECT_TRUE(at::allclose(y, y_padded, 1e-5, 1e-6));
  }
}

TEST(NafNet, ResidualIsOnTheBlurryChannels) {
  // With the ending conv zeroed the output is exactly channels 0..2 of the input: the global
  // residual of N0 (inp) and of the RF-guided Ng (inp[:, :3], DeepDeblurRF).
  at::manual_seed(1);
  NafNet net(SmallOptions(6));
  RandomizeScales(*net);
  {
    at::NoGradGuard no_grad;
    for (auto& item : net->named_parameters()) {
      if (item.key().rfind("ending.", 0) == 0) item.value().zero_();
    }
  }
  const at::Tensor x = at::rand({1, 6, 9, 10});
  EXPECT_TRUE(at::equal(net->forward(x), x.slice(1, 0, 3)));
}

TEST(NafNet, KeyNamesAndShapesMatchTheOfficialList) {
  const NafNetOptions options = SmallOptions(6);
  NafNet net(options);
  const auto expected = NafNetExpectedTensors(options);
  std::map<std::string, std::vector<int64_t>> actual;
  for (const auto& item : net->named_parameters()) {
    actual[item.key()] = item.value().sizes().vec();
  }
  // Hand count: intro + ending (4 tensors), 6 NAFBlocks (1 + 2 encoder, 1 middle, 1 + 1
  // decoder) x 18 tensors, 2 ups, 2 downs x 2.
  EXPECT_EQ(expected.size(), 4u + 6 * 18 + 2 + 4);
  ASSERT_EQ(actual.size(), expected.size());
  for (const auto& [name, shape] : expected) {
    ASSERT_TRUE(actual.count(name)) << name;
    EXPECT_EQ(actual[name], shape) << name;
  }
  // Spot checks against notes/architectures.md (width 4: c = 4, 8 at levels 0, 1; 16 middle).
  EXPECT_EQ(actual["intro.weight"], (std::vector<int64_t>{4, 6, 3, 3}));
  EXPECT_EQ(actual["ending.weight"], (std::vector<int64_t>{3, 4, 3, 3}));
  EXPECT_EQ(actual["encoders.1.1.conv2.weight"], (std::vector<int64_t>{16, 1, 3, 3}));
  EXPECT_EQ(actual["encoders.0.0.sca.1.weight"], (std::vector<int64_t>{4, 4, 1, 1}));
  EXPECT_EQ(actual["encoders.0.0.beta"], (std::vector<int64_t>{1, 4, 1, 1}));
  EXPECT_EQ(actual["middle_blks.0.norm2.bias"], (std::vector<int64_t>{16}));
  EXPECT_EQ(actual["downs.1.weight"], (std::vector<int64_t>{16, 8, 2, 2}));
  EXPECT_EQ(actual["ups.0.0.weight"], (std::vector<int64_t>{32, 16, 1, 1}));
  EXPECT_EQ(actual["decoders.1.0.conv4.weight"], (std::vector<int64_t>{8, 4, 1, 1}));
  EXPECT_EQ(actual.count("ups.0.0.bias"), 0u);
}

TEST(NafNet, ParameterCountsOfTheOfficialConfigs) {
  // Counts computed from the official NAFNet_arch.py (notes/architectures.md section 2).
  NafNetOptions gopro;  // defaults = NAFNet-GoPro-width32
  EXPECT_EQ(CountParameters(NafNetExpectedTensors(gopro)), 17111907);
  NafNetOptions gopro64 = gopro;
  gopro64.width = 64;
  EXPECT_EQ(CountParameters(NafNetExpectedTensors(gopro64)), 67888835);
  NafNetOptions sidd = gopro;
  sidd.encoder_blocks = {2, 2, 4, 8};
  sidd.middle_blocks = 12;
  sidd.decoder_blocks = {2, 2, 2, 2};
  EXPECT_EQ(CountParameters(NafNetExpectedTensors(sidd)), 29159715);
  // The module itself has the same parameters as the list.
  NafNet net(gopro);
  int64_t n = 0;
  for (const at::Tensor& p : net->parameters()) n += p.numel();
  EXPECT_EQ(n, 17111907);
  EXPECT_EQ(net->named_parameters().size(), NafNetExpectedTensors(gopro).size());
}

TEST(NafNet, OptionsAreChecked) {
  NafNetOptions o = SmallOptions(3);
  o.decoder_blocks = {1};
  EXPECT_THROW(o.Check(), UserError);
  o = SmallOptions(3);
  o.in_channels = 2;
  EXPECT_THROW(o.Check(), UserError);
  o = SmallOptions(3);
  o.width = 0;
  EXPECT_THROW(o.Check(), UserError);
  NafNetOptions read;
  ReadNafNetOptions(NafNetOptionsToJson(SmallOptions(6)), "test", &read);
  EXPECT_EQ(NafNetOptionsToJson(read), NafNetOptionsToJson(SmallOptions(6)));
  EXPECT_THROW(ReadNafNetOptions(Json{{"widht", 3}}, "test", &read), UserError);
}

TEST(NafNet, SaveLoadRoundTrip) {
  const std::string dir = testing::MakeTempDir("nafnet_roundtrip");
  const std::string path = dir + "/net.safetensors";
  at::manual_seed(2);
  NafNet a(SmallOptions(6));
  RandomizeScales(*a);
  SaveNafNetWeights(*a, path);
  const SafetensorsFile file = ReadSafetensors(path);
  EXPECT_EQ(file.tensors.size(), NafNetExpectedTensors(SmallOptions(6)).size());
  EXPECT_TRUE(file.Has("encoders.0.0.norm1.weight"));
  NafNet b(SmallOptions(6));
  const at::Tensor x = at::rand({1, 6, 11, 7});
  EXPECT_FALSE(at::allclose(a->forward(x), b->forward(x)));
  const Json record = LoadNafNetWeights(*b, path);
  EXPECT_EQ(record["file"], path);
  EXPECT_EQ(record["sha256"], Sha256File(path));
  EXPECT_TRUE(at::equal(a->forward(x), b->forward(x)));
  std::filesystem::remove_all(dir);
}

void ExpectRefused(NafNetImpl& net, const std::map<std::string, at::Tensor>& tensors,
                   const std::string& path, const std::string& key, const std::string& reason) {
  WriteSafetensors(path, tensors);
  const at::Tensor before = net.named_parameters()["intro.weight"].clone();
  try {
    LoadNafNetWeights(net, path);
    ADD_FAILURE() << "accepted a file with " << reason;
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), path);
    EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(reason), std::string::npos) << e.what();
  }
  // Nothing was copied before the refusal.
  EXPECT_TRUE(at::equal(net.named_parameters()["intro.weight"], before));
}

TEST(NafNet, RefusesMissingWrongShapeNanAndForeignKeys) {
  const std::string dir = testing::MakeTempDir("nafnet_refuse");
  at::manual_seed(3);
  NafNet net(SmallOptions(3));
  const std::map<std::string, at::Tensor> good = NafNetStateDict(*net);
  auto missing = good;
  missing.erase("decoders.0.0.conv5.bias");
  ExpectRefused(*net, missing, dir + "/missing.safetensors", "decoders.0.0.conv5.bias", "missing");
  auto shape = good;
  shape["downs.0.weight"] = at::zeros({8, 4, 3, 3});
  ExpectRefused(*net, shape, dir + "/shape.safetensors", "downs.0.weight", "shape");
  auto nan = good;
  nan["middle_blks.0.gamma"] = nan["middle_blks.0.gamma"].clone();
  nan["middle_blks.0.gamma"].view(-1)[2] = std::nan("");
  ExpectRefused(*net, nan, dir + "/nan.safetensors", "middle_blks.0.gamma", "NaN");
  auto foreign = good;
  foreign["encoders.0.1.conv1.weight"] = at::zeros({8, 4, 1, 1});
  ExpectRefused(*net, foreign, dir + "/foreign.safetensors", "encoders.0.1.conv1.weight",
                "does not have");
  // 3-channel weights in a 6-channel network: intro.weight has the wrong shape.
  NafNet guided(SmallOptions(6));
  ExpectRefused(*guided, good, dir + "/n0_into_ng.safetensors", "intro.weight", "shape");
  std::filesystem::remove_all(dir);
}

// The official LayerNormFunction.backward, written out (arch_util.py).
std::vector<at::Tensor> OfficialLayerNormBackward(const at::Tensor& x, const at::Tensor& weight,
                                                  const at::Tensor& grad_out, double eps) {
  const int64_t c = x.size(1);
  const at::Tensor mu = x.mean(1, true);
  const at::Tensor var = (x - mu).pow(2).mean(1, true);
  const at::Tensor y = (x - mu) / (var + eps).sqrt();
  const at::Tensor g = grad_out * weight.view({1, c, 1, 1});
  const at::Tensor mean_g = g.mean(1, true);
  const at::Tensor mean_gy = (g * y).mean(1, true);
  const at::Tensor gx = 1.0 / at::sqrt(var + eps) * (g - y * mean_gy - mean_g);
  return {gx, (grad_out * y).sum({0, 2, 3}), grad_out.sum({0, 2, 3})};
}

TEST(NafNet, LayerNorm2dMatchesTheOfficialForwardAndBackward) {
  at::manual_seed(4);
  LayerNorm2d norm(5);
  norm->to(at::kDouble);
  {
    at::NoGradGuard no_grad;
    norm->weight.uniform_(0.5, 1.5);
    norm->bias.uniform_(-0.5, 0.5);
  }
  // Channels with a large offset and a small spread, where a careless variance would lose digits.
  const at::Tensor x0 = (at::randn({2, 5, 3, 4}, at::kDouble) * 0.1 + 3.0);
  const at::Tensor grad_out = at::randn({2, 5, 3, 4}, at::kDouble);
  const double eps = norm->eps();
  EXPECT_EQ(eps, 1e-6);

  at::Tensor x = x0.clone().requires_grad_(true);
  const at::Tensor y = norm->forward(x);
  y.backward(grad_out);
  // Plain composite of the official forward, differentiated by autograd.
  at::Tensor xc = x0.clone().requires_grad_(true);
  at::Tensor wc = norm->weight.detach().clone().requires_grad_(true);
  at::Tensor bc = norm->bias.detach().clone().requires_grad_(true);
  const at::Tensor mu = xc.mean(1, true);
  const at::Tensor var = (xc - mu).pow(2).mean(1, true);
  const at::Tensor yc =
      (xc - mu) / (var + eps).sqrt() * wc.view({1, 5, 1, 1}) + bc.view({1, 5, 1, 1});
  yc.backward(grad_out);
  EXPECT_TRUE(at::allclose(y, yc, 1e-12, 1e-12));
  EXPECT_TRUE(at::allclose(x.grad(), xc.grad(), 1e-9, 1e-10));
  EXPECT_TRUE(at::allclose(norm->weight.grad(), wc.grad(), 1e-12, 1e-12));
  EXPECT_TRUE(at::allclose(norm->bias.grad(), bc.grad(), 1e-12, 1e-12));
  // The hand-written official backward is the same analytic gradient.
  const auto official = OfficialLayerNormBackward(x0, norm->weight.detach(), grad_out, eps);
  EXPECT_TRUE(at::allclose(x.grad(), official[0], 1e-9, 1e-10));
  EXPECT_TRUE(at::allclose(norm->weight.grad(), official[1], 1e-12, 1e-12));
  EXPECT_TRUE(at::allclose(norm->bias.grad(), official[2], 1e-12, 1e-12));
  // And a central finite difference on one input element (double: error ~1e-9).
  const double h = 1e-6;
  at::Tensor xp = x0.clone(), xm = x0.clone();
  xp[1][2][0][3] += h;
  xm[1][2][0][3] -= h;
  at::NoGradGuard no_grad;
  const double numeric =
      ((norm->forward(xp) - norm->forward(xm)) * grad_out).sum().item<double>() / (2 * h);
  EXPECT_NEAR(x.grad()[1][2][0][3].item<double>(), numeric, 1e-6);
}

TEST(NafNet, TlcPoolIsTheOfficialLocalBoxMean) {
  // 1x1x3x4 ramp, box k = 2: box sums over 2x2 windows give a 2x3 map, replicate-padded by
  // ((4-3)//2, (4-3+1)//2, (3-2)//2, (3-2+1)//2) = (0, 1, 0, 1).
  const at::Tensor x = at::arange(12, at::kFloat).view({1, 1, 3, 4});
  const at::Tensor pooled = NafNetChannelPool(x, 2);
  const at::Tensor expected =
      at::tensor({2.5f, 3.5f, 4.5f, 4.5f, 6.5f, 7.5f, 8.5f, 8.5f, 6.5f, 7.5f, 8.5f, 8.5f})
          .view({1, 1, 3, 4});
  EXPECT_TRUE(at::allclose(pooled, expected));
  // Box at least the map: the global mean, as in training.
  EXPECT_TRUE(at::allclose(NafNetChannelPool(x, 4), x.mean({2, 3}, true)));
  EXPECT_TRUE(at::allclose(NafNetChannelPool(x, 0), x.mean({2, 3}, true)));
  NafNetOptions o;
  o.tlc_train_size = 256;
  EXPECT_EQ(o.TlcKernel(0), 384);
  EXPECT_EQ(o.TlcKernel(4), 24);
  o.tlc_train_size = 0;
  EXPECT_EQ(o.TlcKernel(0), 0);
}

TEST(NafNet, TlcChangesNothingOnImagesInsideTheWindow) {
  at::manual_seed(5);
  NafNetOptions plain = SmallOptions(3);
  NafNetOptions local = plain;
  local.tlc_train_size = 16;  // windows 24, 12, 6 at levels 0..2
  NafNet a(plain), b(local);
  RandomizeScales(*a);
  {
    at::NoGradGuard no_grad;
    auto pa = a->named_parameters();
    for (auto& item : b->named_parameters()) item.value().copy_(pa[item.key()]);
  }
  const at::Tensor small = at::rand({1, 3, 20, 24});
  EXPECT_TRUE(at::allclose(a->forward(small), b->forward(small), 1e-5, 1e-6));
  const at::Tensor large = at::rand({1, 3, 40, 28});
  EXPECT_FALSE(at::allclose(a->forward(large), b->forward(large), 1e-4, 1e-4));
}

TEST(NafNet, RunNafNetShapeRangeAndMode) {
  at::manual_seed(6);
  NafNet n0(SmallOptions(3));
  NafNet ng(SmallOptions(6));
  RandomizeScales(*n0, 2.0);
  const at::Tensor blurry = at::rand({11, 17, 3});
  const at::Tensor out = RunNafNet(*n0, blurry);
  EXPECT_EQ(out.sizes(), (std::vector<int64_t>{11, 17, 3}));
  EXPECT_TRUE(out.is_contiguous());
  EXPECT_GE(out.min().item<float>(), 0.0f);
  EXPECT_LE(out.max().item<float>(), 1.0f);
  EXPECT_FALSE(out.requires_grad());
  EXPECT_TRUE(n0->is_training());  // restored
  // Same values as the module on NCHW input (clamped).
  at::Tensor direct;
  {
    at::NoGradGuard no_grad;
    direct = n0->forward(blurry.permute({2, 0, 1}).unsqueeze(0)).clamp(0, 1)[0].permute({1, 2, 0});
  }
  EXPECT_TRUE(at::allclose(out, direct, 1e-6, 1e-6));
  const at::Tensor guided = RunNafNet(*ng, blurry, at::rand({11, 17, 3}));
  EXPECT_EQ(guided.sizes(), (std::vector<int64_t>{11, 17, 3}));
  EXPECT_THROW(RunNafNet(*n0, blurry, blurry), UserError);
  EXPECT_THROW(RunNafNet(*ng, blurry), UserError);
  EXPECT_THROW(RunNafNet(*ng, blurry, at::rand({11, 16, 3})), UserError);
}

// Issue 14: libtorch sends a 1x1 convolution of one image to its native kernel on one thread and
// to oneDNN on more (different rounding), which moved N0/Ng's estimates between --threads 1 and
// 2; Conv1x1 always runs the native kernel's GEMM. The feature maps here are large enough
// (8 x 64 x 96 > 20480 values) for libtorch's oneDNN choice.
TEST(NafNet, RunNafNetGivesTheSameBitsAtEveryThreadCount) {
  at::manual_seed(8);
  NafNetOptions o = SmallOptions(3);
  o.width = 8;
  NafNet n0(o);
  o.in_channels = 6;
  NafNet ng(o);
  RandomizeScales(*n0, 2.0);
  RandomizeScales(*ng, 2.0);
  const at::Tensor blurry = at::rand({64, 96, 3});
  const at::Tensor render = at::rand({64, 96, 3});
  const int saved = at::get_num_threads();
  std::vector<at::Tensor> outs;
  for (int threads : {1, 2, 3}) {
    at::set_num_threads(threads);
    outs.push_back(at::cat({RunNafNet(*n0, blurry), RunNafNet(*ng, blurry, render)}, 2));
  }
  at::set_num_threads(saved);
  for (size_t k = 1; k < outs.size(); ++k) {
    EXPECT_TRUE(at::equal(outs[0].view(at::kInt), outs[k].view(at::kInt)))
        << k + 1 << " threads: max |difference| " << (outs[0] - outs[k]).abs().max().item<double>();
  }
}

}  // namespace
}  // namespace wsnerf
