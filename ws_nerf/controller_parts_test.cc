#include "ws_nerf/controller_parts.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <torch/optim/adam.h>

#include <cmath>

#include "core/error.h"

namespace wsnerf {
namespace {

at::TensorOptions Double() { return at::TensorOptions().dtype(at::kDouble); }

at::Tensor Rand(at::IntArrayRef shape, uint64_t seed) {
  at::Generator gen = at::detail::createCPUGenerator(seed);
  return at::rand(shape, gen);
}

double Max(const at::Tensor& t) { return t.max().item<double>(); }
double MaxAbs(const at::Tensor& t) { return t.abs().max().item<double>(); }

// A gray [1,1,6,8] image: 0 in columns 0..3, 1 in columns 4..7 (a vertical step).
at::Tensor StepImage() {
  at::Tensor g = at::zeros({1, 1, 6, 8}, Double());
  g.slice(3, 4).fill_(1.0);
  return g;
}

TEST(ControllerPartsTest, LayoutRoundTrip) {
  const at::Tensor p = Rand({2, 5, 4, 3}, 1);
  const at::Tensor img = PatchesToImages(p);
  EXPECT_EQ(img.sizes(), (at::IntArrayRef{2, 3, 5, 4}));
  EXPECT_EQ(img[1][2][3][0].item<float>(), p[1][3][0][2].item<float>());
  EXPECT_TRUE(at::equal(ImagesToPatches(img), p));
}

TEST(ControllerPartsTest, LuminanceIsRec601) {
  at::Tensor rgb = at::zeros({1, 3, 1, 3}, Double());
  rgb[0][0][0][0] = 1.0;  // red
  rgb[0][1][0][1] = 1.0;  // green
  rgb[0][2][0][2] = 1.0;  // blue
  const at::Tensor y = Luminance(rgb);
  EXPECT_EQ(y.sizes(), (at::IntArrayRef{1, 1, 1, 3}));
  EXPECT_NEAR(y[0][0][0][0].item<double>(), 0.299, 1e-15);
  EXPECT_NEAR(y[0][0][0][1].item<double>(), 0.587, 1e-15);
  EXPECT_NEAR(y[0][0][0][2].item<double>(), 0.114, 1e-15);
}

TEST(ControllerPartsTest, SobelAndLaplacianOfAStep) {
  // Unit step between columns 3 and 4: |Sobel| = 1 + 2 + 1 = 4 on both sides of it and 0
  // elsewhere (the replicate border adds no edge); Laplacian +1 left of it, -1 right of it.
  const at::Tensor g = StepImage();
  const at::Tensor sobel = SobelMagnitude(g);
  const at::Tensor lap = Laplacian(g);
  EXPECT_EQ(sobel.sizes(), g.sizes());
  EXPECT_EQ(lap.sizes(), g.sizes());
  for (int y = 0; y < 6; ++y) {
    for (int x = 0; x < 8; ++x) {
      const double s = sobel[0][0][y][x].item<double>();
      const double l = lap[0][0][y][x].item<double>();
      EXPECT_DOUBLE_EQ(s, (x == 3 || x == 4) ? 4.0 : 0.0) << y << "," << x;
      EXPECT_DOUBLE_EQ(l, x == 3 ? 1.0 : (x == 4 ? -1.0 : 0.0)) << y << "," << x;
    }
  }
  // A diagonal ramp of slope 0.1 per pixel: gx = gy = (1 + 2 + 1) x 2 pixels x 0.1 = 0.8 inside
  // (the kernel's columns are two pixels apart), so |Sobel| = 0.8 sqrt(2); its Laplacian is 0.
  const at::Tensor ramp = (at::arange(8, Double()).view({1, 1, 1, 8}) +
                           at::arange(6, Double()).view({1, 1, 6, 1})) * 0.1;
  EXPECT_NEAR(SobelMagnitude(ramp)[0][0][2][3].item<double>(), 0.8 * std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(MaxAbs(Laplacian(ramp).slice(2, 1, 5).slice(3, 1, 7)), 0.0, 1e-12);
}

TEST(ControllerPartsTest, PhysicalStreamShapesAndZeroDeltas) {
  torch::manual_seed(1);
  PhysicalStream stream;
  EXPECT_EQ(stream.options().FeatureDim(), 68);
  const at::Tensor d = Rand({2, 3, 20, 24}, 2);
  const at::Tensor s = Rand({2, 3, 20, 24}, 3);
  const PhysicalFeatures f = stream.Forward(d, s);
  EXPECT_EQ(f.features.sizes(), (at::IntArrayRef{2, 68}));
  EXPECT_EQ(f.delta_grad.sizes(), (at::IntArrayRef{2, 1, 20, 24}));
  EXPECT_EQ(f.delta_lap.sizes(), (at::IntArrayRef{2, 1, 20, 24}));
  EXPECT_GT(Max(f.delta_grad), 0.1);
  // The statistics sit at 32, 33 (grad) and 66, 67 (lap): mean and population std.
  const at::Tensor g0 = f.delta_grad[0].flatten();
  EXPECT_NEAR(f.features[0][32].item<float>(), g0.mean().item<float>(), 1e-6);
  EXPECT_NEAR(f.features[0][33].item<float>(),
              std::sqrt((g0 * g0).mean().item<float>() - std::pow(g0.mean().item<float>(), 2)),
              1e-5);
  const at::Tensor l1 = f.delta_lap[1].flatten();
  EXPECT_NEAR(f.features[1][66].item<float>(), l1.mean().item<float>(), 1e-6);
  EXPECT_NEAR(f.features[1][67].item<float>(), l1.std(false).item<float>(), 1e-6);

  // Identical D and S: both residual maps and their statistics are exactly zero.
  const PhysicalFeatures same = stream.Forward(d, d);
  EXPECT_EQ(Max(same.delta_grad), 0.0);
  EXPECT_EQ(Max(same.delta_lap), 0.0);
  for (int i : {32, 33, 66, 67}) {
    EXPECT_EQ(same.features.select(1, i).abs().max().item<float>(), 0.0f) << i;
  }
  // A 1x1 crop still works (stride-2 convs with padding).
  EXPECT_EQ(stream.Forward(d.slice(2, 0, 1).slice(3, 0, 1), s.slice(2, 0, 1).slice(3, 0, 1))
                .features.sizes(),
            (at::IntArrayRef{2, 68}));
}

TEST(ControllerPartsTest, PhysicalStreamGradientsReachOnlyItsParameters) {
  torch::manual_seed(2);
  PhysicalStream stream;
  at::Tensor d = Rand({1, 3, 16, 16}, 4).requires_grad_(true);
  at::Tensor s = Rand({1, 3, 16, 16}, 5).requires_grad_(true);
  stream.Forward(d, s).features.sum().backward();
  EXPECT_FALSE(d.grad().defined());
  EXPECT_FALSE(s.grad().defined());
  int with_grad = 0;
  for (const auto& p : stream.parameters()) with_grad += p.grad().defined() ? 1 : 0;
  EXPECT_EQ(with_grad, 8);  // 4 convolutions x (weight, bias)
}

TEST(ControllerPartsTest, SemanticDeltaHandValues) {
  const at::Tensor cls_d = at::tensor({1.0, 0.0, 3.0, 0.0}, Double()).view({2, 2});
  const at::Tensor cls_s = at::tensor({0.0, 2.0, -1.0, 0.0}, Double()).view({2, 2});
  // Row 0: orthogonal (distance 1); row 1: opposite (distance 2).
  at::Tensor pd = at::zeros({2, 3, 2}, Double());
  at::Tensor ps = at::zeros({2, 3, 2}, Double());
  pd[0][0][0] = 3.0;  // mean over 3 tokens: 1
  ps[0][1][1] = 6.0;  // mean: 2
  const at::Tensor delta = SemanticDelta(cls_d, cls_s, pd, ps);
  EXPECT_EQ(delta.sizes(), (at::IntArrayRef{2, 3}));
  EXPECT_NEAR(delta[0][0].item<double>(), 1.0, 1e-15);
  EXPECT_NEAR(delta[0][1].item<double>(), 2.0, 1e-15);
  EXPECT_NEAR(delta[0][2].item<double>(), 1.0, 1e-12);
  EXPECT_NEAR(delta[1][2].item<double>(), 2.0, 1e-12);
  EXPECT_NEAR(delta[1][0].item<double>(), 0.0, 1e-15);
  // Same tokens: 385 zeros for ViT-S sizes.
  const at::Tensor cls = Rand({1, 384}, 6), tok = Rand({1, 256, 384}, 7);
  const at::Tensor zero = SemanticDelta(cls, cls, tok, tok);
  EXPECT_EQ(zero.sizes(), (at::IntArrayRef{1, 385}));
  EXPECT_LT(MaxAbs(zero), 1e-6);
}

TEST(ControllerPartsTest, MseObservationAndObserverMlp) {
  const at::Tensor d = at::full({2, 3, 4, 4}, 0.5);
  const at::Tensor s = at::full({2, 3, 4, 4}, 0.25);
  const at::Tensor obs = MseObservation(d, s);
  EXPECT_EQ(obs.sizes(), (at::IntArrayRef{2, 2}));
  EXPECT_NEAR(obs[1][0].item<float>(), 0.0625f, 1e-7);
  EXPECT_NEAR(obs[1][1].item<float>(), std::log(0.0625 + 1e-8), 1e-6);
  EXPECT_NEAR(MseObservation(d, d)[0][1].item<float>(), std::log(1e-8), 1e-4);

  torch::manual_seed(3);
  ObserverMlp full;
  EXPECT_EQ(full.Forward(Rand({1, 453}, 8)).sizes(), (at::IntArrayRef{1, 128}));
  ObserverMlpOptions ablation;
  ablation.in_dim = 2;
  ObserverMlp small(ablation);
  EXPECT_EQ(small.Forward(obs).sizes(), (at::IntArrayRef{2, 128}));
  EXPECT_THROW(full.Forward(obs), std::logic_error);
  // The hidden layer is 64 wide: 453*64 + 64 + 64*128 + 128 parameters.
  int64_t count = 0;
  for (const auto& p : full.parameters()) count += p.numel();
  EXPECT_EQ(count, 453 * 64 + 64 + 64 * 128 + 128);
  ObserverMlpOptions bad;
  bad.hidden_dim = 0;
  EXPECT_THROW(bad.Check(), UserError);
}

TEST(ControllerPartsTest, RoutingIsADistributionWithTemperatureLimits) {
  torch::manual_seed(4);
  ControllerHeads heads;
  const at::Tensor h = at::randn({5, 128});
  const at::Tensor w = heads.Route(h);
  EXPECT_EQ(w.sizes(), (at::IntArrayRef{5, 3}));
  EXPECT_GE(w.min().item<float>(), 0.0f);
  EXPECT_LT(MaxAbs(w.sum(1) - 1.0), 1e-6);
  // Hand formula: softmax(W_r h / tau) with the module's own weights.
  const at::Tensor logits = at::matmul(h, heads.named_parameters()["route.weight"].t());
  EXPECT_LT(MaxAbs(w - at::softmax(logits, 1)), 1e-6);
  EXPECT_LT(MaxAbs(heads.RouteLogits(h) - logits), 1e-5);

  const at::Tensor argmax = logits.argmax(1);
  ControllerHeadsOptions cold;
  cold.temperature = 1e-4;
  ControllerHeads cold_heads(cold);
  cold_heads.named_parameters()["route.weight"].detach().copy_(
      heads.named_parameters()["route.weight"].detach());
  const at::Tensor w_cold = cold_heads.Route(h);
  // With every row's top-two logit gap above 0.01 (measured: 0.63), exp(-gap / 1e-4) < 1e-43:
  // one-hot.
  const at::Tensor top2 = std::get<0>(logits.topk(2, 1));
  EXPECT_GT((top2.select(1, 0) - top2.select(1, 1)).min().item<float>(), 0.01f);
  for (int i = 0; i < 5; ++i) {
    EXPECT_NEAR(w_cold[i][argmax[i].item<int64_t>()].item<float>(), 1.0f, 1e-6) << i;
  }
  ControllerHeadsOptions hot;
  hot.temperature = 1e6;
  ControllerHeads hot_heads(hot);
  EXPECT_LT(MaxAbs(hot_heads.Route(h) - 1.0 / 3.0), 1e-5);
  ControllerHeadsOptions bad;
  bad.temperature = 0;
  EXPECT_THROW(bad.Check(), UserError);
}

TEST(ControllerPartsTest, ConfidenceAndOffsetHandFormulas) {
  torch::manual_seed(5);
  ControllerHeads heads;
  const at::Tensor h = at::randn({2, 128});
  auto params = heads.named_parameters();
  const at::Tensor wc = params["confidence.weight"], bc = params["confidence.bias"];
  const at::Tensor wo = params["offset.weight"];
  EXPECT_EQ(params.find("offset.bias"), nullptr);  // offset = 0.5 tanh(w_o . H), no bias
  const at::Tensor c = heads.Confidence(h);
  const at::Tensor o = heads.Offset(h);
  EXPECT_EQ(c.sizes(), (at::IntArrayRef{2}));
  EXPECT_EQ(o.sizes(), (at::IntArrayRef{2}));
  for (int i = 0; i < 2; ++i) {
    const double z = (h[i] * wc[0]).sum().item<double>() + bc[0].item<double>();
    EXPECT_NEAR(c[i].item<double>(), 1.0 / (1.0 + std::exp(-z)), 1e-6);
    const double zo = (h[i] * wo[0]).sum().item<double>();
    EXPECT_NEAR(o[i].item<double>(), 0.5 * std::tanh(zo), 1e-6);
  }
  // The offset is bounded by 0.5 whatever H.
  EXPECT_LE(MaxAbs(heads.Offset(h * 1e4)), 0.5);
  EXPECT_GT(MaxAbs(heads.Offset(h * 1e4)), 0.4999);
}

TEST(ControllerPartsTest, GaussianLowpassMatchesOpenCv) {
  // cv::GaussianBlur with ksize 2 ceil(3 sigma) + 1 and BORDER_REPLICATE, in double; sigma 3
  // has a 19-tap kernel, wider than the 16-pixel patch.
  const at::Tensor img = Rand({16, 16}, 9).to(at::kDouble).contiguous();
  for (double sigma : {0.8, 2.0, 3.0}) {
    const int k = 2 * static_cast<int>(std::ceil(3 * sigma)) + 1;
    cv::Mat src(16, 16, CV_64F, img.data_ptr<double>()), dst;
    cv::GaussianBlur(src, dst, cv::Size(k, k), sigma, sigma, cv::BORDER_REPLICATE);
    const at::Tensor ours = GaussianLowpass(img.view({1, 1, 16, 16}), sigma);
    double diff = 0;
    for (int y = 0; y < 16; ++y) {
      for (int x = 0; x < 16; ++x) {
        diff = std::max(diff, std::abs(ours[0][0][y][x].item<double>() - dst.at<double>(y, x)));
      }
    }
    EXPECT_LT(diff, 1e-12) << sigma;  // measured <= 4.5e-16
  }
}

TEST(ControllerPartsTest, ExpertsHandValues) {
  const at::Tensor d = Rand({2, 3, 16, 16}, 10);
  const at::Tensor s = Rand({2, 3, 16, 16}, 11);
  const at::Tensor e = MakeExperts(d, s, 2.0);
  EXPECT_EQ(e.sizes(), (at::IntArrayRef{3, 2, 3, 16, 16}));
  EXPECT_TRUE(at::equal(e[0], d));
  EXPECT_TRUE(at::equal(e[1], s));
  const at::Tensor e3 =
      (GaussianLowpass(s, 2.0) + d - GaussianLowpass(d, 2.0)).clamp(0, 1);
  EXPECT_TRUE(at::equal(e[2], e3));
  // E3 of D = S is D; of constant images it is S's constant (low-pass of a constant is itself).
  EXPECT_LT(MaxAbs(MakeExperts(d, d, 2.0)[2] - d), 1e-6);
  const at::Tensor e_const = MakeExperts(at::full({1, 3, 8, 8}, 0.3), at::full({1, 3, 8, 8}, 0.6), 1.5);
  EXPECT_LT(MaxAbs(e_const[2] - 0.6), 1e-6);
  EXPECT_EQ(MakeExperts(d, s, 2.0, 1).sizes(), (at::IntArrayRef{1, 2, 3, 16, 16}));
  EXPECT_THROW(MakeExperts(d, s, 2.0, 4), UserError);
}

TEST(ControllerPartsTest, TextureMaskIsSigmoidOfLogitsPlusOffset) {
  torch::manual_seed(6);
  TextureMaskNet net;
  const at::Tensor d = Rand({2, 3, 10, 12}, 12);
  const at::Tensor s = Rand({2, 3, 10, 12}, 13);
  const at::Tensor logits = net.Logits(d, s);
  EXPECT_EQ(logits.sizes(), (at::IntArrayRef{2, 1, 10, 12}));
  const at::Tensor m = net.Forward(d, s, at::full({1}, 0.3));
  EXPECT_LT(MaxAbs(m - at::sigmoid(logits + 0.3)), 1e-6);
  EXPECT_GT(m.min().item<float>(), 0.0f);
  EXPECT_LT(m.max().item<float>(), 1.0f);
  const at::Tensor per_image = net.Forward(d, s, at::tensor({-0.5f, 0.5f}));
  EXPECT_LT(MaxAbs(per_image[0] - at::sigmoid(logits[0] - 0.5)), 1e-6);
  EXPECT_LT(MaxAbs(per_image[1] - at::sigmoid(logits[1] + 0.5)), 1e-6);
  // 6 -> 16 -> 1, 3x3.
  int64_t count = 0;
  for (const auto& p : net.parameters()) count += p.numel();
  EXPECT_EQ(count, 6 * 16 * 9 + 16 + 16 * 9 + 1);
}

TEST(ControllerPartsTest, GuideIsDWhereTheMaskIsZero) {
  const at::Tensor d = Rand({2, 3, 8, 8}, 14);
  const at::Tensor s = Rand({2, 3, 8, 8}, 15);
  const at::Tensor experts = MakeExperts(d, s, 1.5);
  at::Tensor mask = Rand({2, 1, 8, 8}, 16);
  mask.slice(3, 0, 4).zero_();  // left half M = 0
  for (const auto& w : {at::tensor({0.2f, 0.5f, 0.3f}), at::tensor({0.0f, 1.0f, 0.0f}),
                        at::tensor({0.0f, 0.0f, 1.0f})}) {
    const at::Tensor guide = ComposeGuide(w, mask, experts, d);
    EXPECT_EQ(guide.sizes(), d.sizes());
    EXPECT_LT(MaxAbs(guide.slice(3, 0, 4) - d.slice(3, 0, 4)), 1e-6);
    EXPECT_LT(MaxAbs(ComposeGuide(w, at::zeros_like(mask), experts, d) - d), 1e-6);
    // Term by term: sum_k W_k [M E_k + (1 - M) D].
    at::Tensor hand = at::zeros_like(d);
    for (int k = 0; k < 3; ++k) {
      hand += w[k].item<float>() * (mask * experts[k] + (1 - mask) * d);
    }
    EXPECT_LT(MaxAbs(guide - hand), 1e-6);
  }
  // M = 1 with all weight on E2 gives S; M = 0.5 with weights (0.5, 0.5, 0) gives
  // 0.5 (0.5 D + 0.5 S) + 0.5 D = 0.75 D + 0.25 S.
  EXPECT_LT(MaxAbs(ComposeGuide(at::tensor({0.0f, 1.0f, 0.0f}), at::ones_like(mask), experts, d) - s),
            1e-6);
  EXPECT_LT(MaxAbs(ComposeGuide(at::tensor({0.5f, 0.5f, 0.0f}), at::full_like(mask, 0.5), experts,
                                d) -
                   (0.75 * d + 0.25 * s)),
            1e-6);
}

TEST(ControllerPartsTest, GuideForPatchesMatchesTheImagePath) {
  torch::manual_seed(7);
  TextureMaskNet net;
  const at::Tensor dp = Rand({4, 16, 16, 3}, 17);
  const at::Tensor sp = Rand({4, 16, 16, 3}, 18);
  const at::Tensor w = at::tensor({0.2f, 0.5f, 0.3f}).view({1, 3});
  const at::Tensor offset = at::full({1}, 0.1);
  const PatchGuide pg = GuideForPatches(net, w, offset, dp, sp, 2.0);
  EXPECT_EQ(pg.guide.sizes(), dp.sizes());
  EXPECT_EQ(pg.mask.sizes(), (at::IntArrayRef{4, 16, 16, 1}));
  const at::Tensor d = PatchesToImages(dp), s = PatchesToImages(sp);
  const at::Tensor m = net.Forward(d, s, offset);
  const at::Tensor guide = ComposeGuide(w, m, MakeExperts(d, s, 2.0), d);
  EXPECT_LT(MaxAbs(pg.guide - ImagesToPatches(guide)), 1e-6);
  EXPECT_LT(MaxAbs(pg.mask - ImagesToPatches(m)), 1e-7);
  // The no-fusion form: one expert (D) gives D whatever the mask.
  const PatchGuide one = GuideForPatches(net, at::ones({1}), offset, dp, sp, 2.0);
  EXPECT_LT(MaxAbs(one.guide - dp), 1e-6);
}

TEST(ControllerPartsTest, ConfidenceTargetHandValues) {
  EXPECT_DOUBLE_EQ(ConfidenceTarget(-0.2, 0.8, 0.05, 0.5), 0.4);   // kappa * C_prev
  EXPECT_DOUBLE_EQ(ConfidenceTarget(0.3, 0.8, 0.05, 0.5), 0.85);   // C_prev + eta_up
  EXPECT_DOUBLE_EQ(ConfidenceTarget(0.3, 0.98, 0.05, 0.5), 1.0);   // capped at 1
  EXPECT_DOUBLE_EQ(ConfidenceTarget(0.0, 0.5, 0.05, 0.5), 0.55);   // R = 0 counts as >= 0
}

TEST(ControllerPartsTest, RoutingTargetHandValues) {
  const at::Tensor w = at::tensor({0.2, 0.5, 0.3}, Double());
  const at::Tensor up = RoutingTarget(0.1, w, 0.1, 0);
  EXPECT_NEAR(up[0].item<double>(), 0.18, 1e-15);
  EXPECT_NEAR(up[1].item<double>(), 0.55, 1e-15);
  EXPECT_NEAR(up[2].item<double>(), 0.27, 1e-15);
  const at::Tensor down = RoutingTarget(-0.1, w.view({1, 3}), 0.1, 0);
  EXPECT_EQ(down.sizes(), (at::IntArrayRef{1, 3}));
  EXPECT_NEAR(down[0][0].item<double>(), 0.28, 1e-15);
  EXPECT_NEAR(down[0][1].item<double>(), 0.45, 1e-15);
  EXPECT_NEAR(down[0][2].item<double>(), 0.27, 1e-15);
  EXPECT_NEAR(down.sum().item<double>(), 1.0, 1e-15);
  // Ties go to the lowest index.
  const at::Tensor tie = RoutingTarget(1.0, at::tensor({0.4, 0.4, 0.2}, Double()), 0.5, 2);
  EXPECT_NEAR(tie[0].item<double>(), 0.7, 1e-15);
  EXPECT_NEAR(tie[1].item<double>(), 0.2, 1e-15);
}

TEST(ControllerPartsTest, MaskTargetHandValues) {
  const at::Tensor g = at::tensor({0.0, 1.0, 2.0, 1.0}, Double()).view({1, 1, 2, 2});  // mean 1
  const at::Tensor m = MaskTarget(g);
  EXPECT_DOUBLE_EQ(m[0][0][0][0].item<double>(), 1.0);  // delta_grad = 0 -> 1
  EXPECT_NEAR(m[0][0][0][1].item<double>(), std::exp(-1.0), 1e-15);
  EXPECT_NEAR(m[0][0][1][0].item<double>(), std::exp(-2.0), 1e-15);
  // Per image: a second image scaled by 10 has the same target; an all-zero one gives 1.
  const at::Tensor batch = at::cat({g, 10 * g, at::zeros_like(g)}, 0);
  const at::Tensor mb = MaskTarget(batch);
  EXPECT_LT(MaxAbs(mb[1] - m[0]), 1e-15);
  EXPECT_TRUE(at::equal(mb[2], at::ones_like(g[0])));
}

TEST(ControllerPartsTest, ControllerLossHandValuesAndMinimum) {
  // C = 0.5 vs c* = 1, W = (0.5, 0.5) vs W* = (1, 0), M = 0.5 vs M* = 0: each term is ln 2.
  const at::Tensor c = at::full({1}, 0.5, Double());
  const at::Tensor w = at::tensor({0.5, 0.5}, Double()).view({1, 2});
  const at::Tensor ws = at::tensor({1.0, 0.0}, Double()).view({1, 2});
  const at::Tensor m = at::full({1, 1, 3, 3}, 0.5, Double());
  const ControllerLossTerms t =
      ControllerLoss(c, at::ones_like(c), w, ws, m, at::zeros_like(m), 2.0);
  EXPECT_NEAR(t.confidence.item<double>(), std::log(2.0), 1e-12);
  EXPECT_NEAR(t.routing.item<double>(), std::log(2.0), 1e-12);
  EXPECT_NEAR(t.mask.item<double>(), std::log(2.0), 1e-12);
  EXPECT_NEAR(t.total.item<double>(), 4.0 * std::log(2.0), 1e-12);

  // At the targets: BCE has zero gradient (its minimum, the target's entropy), KL is 0 and has
  // zero gradient with respect to the routing logits.
  at::Tensor ct = at::full({1}, 0.7, Double()).requires_grad_(true);
  at::Tensor logits = at::tensor({0.3, -1.0, 0.5}, Double()).view({1, 3}).requires_grad_(true);
  const at::Tensor wt = at::softmax(logits, 1);
  at::Tensor mt = Rand({1, 1, 4, 4}, 19).to(at::kDouble).clamp(0.05, 0.95).requires_grad_(true);
  const ControllerLossTerms at_target =
      ControllerLoss(ct, ct.detach(), wt, wt.detach(), mt, mt.detach(), 1.0);
  EXPECT_NEAR(at_target.routing.item<double>(), 0.0, 1e-15);
  EXPECT_NEAR(at_target.confidence.item<double>(),
              -(0.7 * std::log(0.7) + 0.3 * std::log(0.3)), 1e-12);
  at_target.total.backward();
  EXPECT_LT(MaxAbs(ct.grad()), 1e-12);
  EXPECT_LT(MaxAbs(logits.grad()), 1e-12);
  EXPECT_LT(MaxAbs(mt.grad()), 1e-12);
  // Away from them the gradients are not zero.
  at::Tensor ct2 = at::full({1}, 0.7, Double()).requires_grad_(true);
  ControllerLoss(ct2, at::full({1}, 0.4, Double()), wt.detach(), wt.detach(), mt.detach(),
                 mt.detach(), 1.0)
      .total.backward();
  EXPECT_GT(MaxAbs(ct2.grad()), 0.1);
  // A target expert the softmax has underflowed to 0 still gives a finite loss.
  const at::Tensor w0 = at::tensor({1.0, 0.0}, Double()).view({1, 2});
  EXPECT_TRUE(std::isfinite(ControllerLoss(c, c, w0, ws.flip(1), m, m, 1.0).total.item<double>()));
}

TEST(ControllerPartsTest, OptionChecks) {
  OnlineUpdateOptions u;
  EXPECT_NO_THROW(u.Check());
  u.kappa = 1.5;
  EXPECT_THROW(u.Check(), UserError);
  PhysicalStreamOptions p;
  p.out_channels = 0;
  EXPECT_THROW(p.Check(), UserError);
  TextureMaskOptions t;
  t.hidden_channels = 0;
  EXPECT_THROW(t.Check(), UserError);
  ControllerHeadsOptions h;
  h.num_experts = 4;
  EXPECT_THROW(h.Check(), UserError);
  EXPECT_THROW(GaussianLowpass(at::zeros({1, 3, 4, 4}), 0.0), UserError);
}

// The online update moves the heads the way the reward says (SPEC 6): after a non-negative
// reward C rises toward c* = min(1, C + eta) and the routing sharpens on its argmax; after a
// negative one C falls toward kappa C and the routing moves to the conservative expert E1. Ten
// Adam steps at the controller's rate (6e-4) on the full loss, from a random state H.
TEST(ControllerPartsTest, PseudoTargetsMoveConfidenceAndRoutingTheWayTheRewardSays) {
  for (const double reward : {+0.5, -0.5}) {
    torch::manual_seed(3);
    ControllerHeads heads;
    // A state whose routing does not already prefer E1, so both directions can be told apart.
    at::Tensor h;
    for (uint64_t seed = 11; seed < 40; ++seed) {
      h = Rand({1, 128}, seed) * 2.0 - 1.0;
      if (heads.Route(h).argmax(1).item<int64_t>() != kConservativeExpert) break;
    }
    torch::optim::Adam adam(heads.parameters(), torch::optim::AdamOptions(6e-4));
    const double c0 = heads.Confidence(h).item<double>();
    const at::Tensor w0 = heads.Route(h).detach();
    const int argmax = static_cast<int>(w0.argmax(1).item<int64_t>());
    ASSERT_NE(argmax, kConservativeExpert);
    const double c_star = ConfidenceTarget(reward, c0, 0.05, 0.5);
    const at::Tensor w_star = RoutingTarget(reward, w0, 0.1, kConservativeExpert);
    const at::Tensor mask = at::full({1, 1, 4, 4}, 0.5);
    for (int step = 0; step < 10; ++step) {
      const at::Tensor c = heads.Confidence(h);
      ControllerLossTerms terms = ControllerLoss(c, at::full_like(c, c_star), heads.Route(h),
                                                 w_star, mask, mask, 0.0);
      adam.zero_grad();
      terms.total.backward();
      adam.step();
    }
    const double c1 = heads.Confidence(h).item<double>();
    const at::Tensor w1 = heads.Route(h).detach();
    if (reward >= 0) {
      EXPECT_GT(c_star, c0);
      EXPECT_GT(c1, c0) << "a good reward raises the confidence";
      EXPECT_GT(w1[0][argmax].item<double>(), w0[0][argmax].item<double>());
    } else {
      EXPECT_LT(c_star, c0);
      EXPECT_LT(c1, c0) << "a bad reward lowers the confidence";
      EXPECT_GT(w1[0][kConservativeExpert].item<double>(),
                w0[0][kConservativeExpert].item<double>());
      EXPECT_LT(w1[0][argmax].item<double>(), w0[0][argmax].item<double>());
    }
  }
}

}  // namespace
}  // namespace wsnerf
