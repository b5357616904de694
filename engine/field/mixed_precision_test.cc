#include "engine/field/mixed_precision.h"

#include <gtest/gtest.h>
#include <torch/csrc/autograd/autograd.h>

#include <fstream>
#include <sstream>
#include <string>

#include "core/error.h"
#include "engine/field/field.h"
#include "engine/field/renderer.h"

namespace wsnerf {
namespace {

// max |a - b| / max |b|: the error relative to the tensor's scale (bf16 keeps 8 significant bits,
// so elementwise relative errors of near-zero entries say nothing).
double ScaledError(const at::Tensor& a, const at::Tensor& b) {
  const double scale = b.abs().max().item<double>();
  return (a.to(at::kDouble) - b.to(at::kDouble)).abs().max().item<double>() / std::max(scale, 1e-30);
}

TEST(MixedPrecision, ResolvesNames) {
  EXPECT_EQ(ResolvePrecision("fp32"), Precision::kFloat32);
  EXPECT_EQ(ResolvePrecision("bf16"), Precision::kBFloat16);
  EXPECT_EQ(ResolvePrecision("auto", "cuda"), Precision::kFloat32);
  EXPECT_EQ(ResolvePrecision("auto", "cpu"),
            CpuHasNativeBf16() && HasOneDnn() ? Precision::kBFloat16 : Precision::kFloat32);
  EXPECT_THROW(ResolvePrecision("fp16"), UserError);
  EXPECT_THROW(CheckPrecisionName("BF16", "trainer.precision"), UserError);
  EXPECT_EQ(PrecisionName(Precision::kBFloat16), "bf16");
  const Json j = PrecisionJson("fp32");
  EXPECT_EQ(j.at("requested"), "fp32");
  EXPECT_EQ(j.at("resolved"), "fp32");
  EXPECT_EQ(j.at("onednn").get<bool>(), HasOneDnn());
}

// cpuid (what CpuHasNativeBf16 reads) agrees with the kernel's view of the CPU.
TEST(MixedPrecision, DetectionAgreesWithProcCpuinfo) {
  std::ifstream in("/proc/cpuinfo");
  if (!in) GTEST_SKIP() << "no /proc/cpuinfo";
  std::string line, flags;
  while (std::getline(in, line)) {
    if (line.rfind("flags", 0) == 0) {
      flags = " " + line.substr(line.find(':') + 1) + " ";
      break;
    }
  }
  if (flags.empty()) GTEST_SKIP() << "no flags line (not x86?)";
  const bool listed = flags.find(" avx512_bf16 ") != std::string::npos ||
                      flags.find(" amx_bf16 ") != std::string::npos;
  EXPECT_EQ(CpuHasNativeBf16(), listed) << flags;
}

TEST(MixedPrecision, LinearInBf16MatchesFloat32AndGivesFloat32Gradients) {
  at::manual_seed(20);
  torch::nn::Linear layer(64, 48);
  at::Tensor x = at::randn({512, 64}).requires_grad_(true);
  at::Tensor g = at::randn({512, 48});
  at::Tensor y32 = LinearIn(Precision::kFloat32, x, layer);
  EXPECT_TRUE(at::equal(y32, layer->forward(x)));  // the float32 path is the layer's own
  auto grads32 = torch::autograd::grad({y32}, {x, layer->weight, layer->bias}, {g});
  at::Tensor y16 = LinearIn(Precision::kBFloat16, x, layer);
  EXPECT_EQ(y16.scalar_type(), at::kBFloat16);
  auto grads16 = torch::autograd::grad({y16}, {x, layer->weight, layer->bias}, {g.to(at::kBFloat16)});
  // bf16 keeps 8 significant bits (relative rounding 2^-9 = 0.002 per operand and result).
  // Measured: values 0.0036, gradients 0.0033-0.0042 of each tensor's largest entry; bound 0.02.
  EXPECT_LT(ScaledError(y16, y32), 0.02);
  for (size_t i = 0; i < grads32.size(); ++i) {
    EXPECT_EQ(grads16[i].scalar_type(), at::kFloat) << i;
    EXPECT_LT(ScaledError(grads16[i], grads32[i]), 0.02) << i;
  }
}

FieldOptions ParityField(const std::string& precision) {
  FieldOptions o;
  o.encoding.num_levels = 8;
  o.encoding.log2_table_size = 12;
  o.encoding.max_resolution = 256;
  // Features of order 1 (not tcnn's 1e-4), so that the MLPs see inputs as a trained field does.
  o.encoding.init_scale = 0.5;
  o.contraction.type = ContractionType::kAabb;
  o.precision = precision;
  return o;
}

struct FieldRun {
  at::Tensor sigma, rgb;
  std::vector<at::Tensor> grads;  // every parameter, then positions and directions
};

FieldRun RunField(const std::string& precision, const at::Tensor& x, const at::Tensor& d,
                  const at::Tensor& w_sigma, const at::Tensor& w_rgb) {
  at::manual_seed(21);  // the same initial weights for both precisions
  RadianceField field(ParityField(precision));
  at::Tensor xs = x.clone().requires_grad_(true), ds = d.clone().requires_grad_(true);
  FieldOutput out = field.Query(xs, ds);
  at::Tensor loss = (out.sigma * w_sigma).sum() + (out.rgb * w_rgb).sum();
  std::vector<at::Tensor> inputs = field.parameters();
  inputs.push_back(xs);
  inputs.push_back(ds);
  return {out.sigma.detach(), out.rgb.detach(), torch::autograd::grad({loss}, inputs)};
}

// The whole field (hash grid, density and colour MLPs, SH, activations) in bf16 against float32:
// the same weights, values and the gradients of every parameter, the positions and directions.
TEST(MixedPrecision, FieldBf16MatchesFloat32ValuesAndGradients) {
  at::manual_seed(22);
  const int64_t n = 2048;
  at::Tensor x = at::rand({n, 3}) * 1.8 - 0.9;
  at::Tensor d = at::randn({n, 3});
  at::Tensor w_sigma = at::randn({n}), w_rgb = at::randn({n, 3});
  const FieldRun a = RunField("fp32", x, d, w_sigma, w_rgb);
  const FieldRun b = RunField("bf16", x, d, w_sigma, w_rgb);
  EXPECT_EQ(b.sigma.scalar_type(), at::kFloat);
  EXPECT_EQ(b.rgb.scalar_type(), at::kFloat);
  // Measured: sigma 0.0008, rgb 0.0003 of the largest value; bounds ~6x that.
  EXPECT_LT(ScaledError(b.sigma, a.sigma), 0.005);
  EXPECT_LT(ScaledError(b.rgb, a.rgb), 0.002);
  // Gradients, each relative to its tensor's largest entry. Measured: 0.002-0.13, the largest for
  // the positions (a sum over levels with cancellations) and the first colour layer (whose ReLU
  // masks differ where pre-activations round across zero); bound 0.25. As directions: cosine
  // 0.9983 at worst (first colour layer), bound 0.995.
  ASSERT_EQ(a.grads.size(), b.grads.size());
  for (size_t i = 0; i < a.grads.size(); ++i) {
    EXPECT_EQ(b.grads[i].scalar_type(), at::kFloat) << i;
    EXPECT_LT(ScaledError(b.grads[i], a.grads[i]), 0.25) << "gradient " << i;
    // And on the whole: the cosine between the two gradients.
    const double cosine = (a.grads[i] * b.grads[i]).sum().item<double>() /
                          (a.grads[i].norm().item<double>() * b.grads[i].norm().item<double>());
    EXPECT_GT(cosine, 0.995) << "gradient " << i;
  }
}

// A rendered batch (marching, field, compositing, background) and its gradient w.r.t. the ray
// origins (what pose optimisation sees), bf16 against float32.
TEST(MixedPrecision, RenderBf16MatchesFloat32) {
  at::manual_seed(24);
  const int64_t n = 256;
  at::Tensor o = at::rand({n, 3}) * 0.6 - 0.3;
  o.select(1, 2).fill_(-1.5);
  at::Tensor d = at::rand({n, 3}) * 0.4 - 0.2;
  d.select(1, 2).fill_(1.0);
  at::Tensor w = at::randn({n, 3});
  RenderOptions r;
  r.near = 0.5;
  r.far = 2.5;
  r.max_samples_per_ray = 32;
  at::Tensor rgb[2], grad[2];
  const char* names[2] = {"fp32", "bf16"};
  for (int k = 0; k < 2; ++k) {
    at::manual_seed(25);
    RadianceField field(ParityField(names[k]));
    at::Tensor origins = o.clone().requires_grad_(true);
    RenderOutput out = Render(field, Rays{origins, d}, r);
    (out.rgb * w).sum().backward();
    rgb[k] = out.rgb.detach();
    grad[k] = origins.grad();
  }
  // Measured: rgb 0.0002, origin gradients 0.05 of the largest value (cosine 0.9997); bounds
  // 4-10x.
  EXPECT_LT(ScaledError(rgb[1], rgb[0]), 0.002);
  EXPECT_LT(ScaledError(grad[1], grad[0]), 0.2);
  const double cosine = (grad[0] * grad[1]).sum().item<double>() /
                        (grad[0].norm().item<double>() * grad[1].norm().item<double>());
  EXPECT_GT(cosine, 0.998);
}

TEST(MixedPrecision, FieldResolvesItsPrecision) {
  at::manual_seed(23);
  RadianceField field(ParityField("fp32"));
  EXPECT_EQ(field.precision(), Precision::kFloat32);
  RadianceField mixed(ParityField("bf16"));
  EXPECT_EQ(mixed.precision(), Precision::kBFloat16);
  FieldOptions bad = ParityField("half");
  EXPECT_THROW(bad.Check(), UserError);
}

}  // namespace
}  // namespace wsnerf
