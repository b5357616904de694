#include "ws_nerf/mamba.h"

#include <gtest/gtest.h>

#include <torch/csrc/autograd/grad_mode.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "core/error.h"

namespace wsnerf {
namespace {

at::Tensor Param(torch::nn::Module& m, const std::string& name) {
  auto params = m.named_parameters();
  const at::Tensor* p = params.find(name);
  EXPECT_NE(p, nullptr) << name;
  return p != nullptr ? *p : at::Tensor();
}

// Random parameters far from the initialisation (the tests must not rely on A = -(1..N), D = 1
// or small dt): weights ~ N(0, (1.5^2)/fan_in) so that activations stay O(1), dt around
// softplus(-1) ~ 0.3 with spread, A = -exp(N(0, 0.5^2)).
void Randomize(torch::nn::Module& m, uint64_t seed) {
  at::manual_seed(seed);
  torch::NoGradGuard no_grad;
  for (auto& item : m.named_parameters()) {
    at::Tensor p = item.value();
    const std::string& name = item.key();
    if (name == "A_log") {
      p.copy_(at::randn_like(p) * 0.5);
    } else if (name == "dt_proj.bias") {
      p.copy_(at::randn_like(p) * 0.5 - 1.0);
    } else if (name == "D" || p.dim() == 1) {
      p.copy_(at::randn_like(p) * 0.5);
    } else {
      p.copy_(at::randn_like(p) * (1.0 / std::sqrt(static_cast<double>(p.size(-1)))));
    }
  }
}

double MaxAbsDiff(const at::Tensor& a, const at::Tensor& b) {
  return (a - b).abs().max().item<double>();
}

MambaOptions Small() {
  MambaOptions o;
  o.d_model = 16;
  o.d_state = 4;
  return o;  // d_inner 32, dt_rank 1, d_conv 4
}

// Odd sizes and the non-default switches: in/out biases on, conv bias off, explicit dt_rank.
MambaOptions Odd() {
  MambaOptions o;
  o.d_model = 12;
  o.d_state = 5;
  o.d_conv = 3;
  o.expand = 1;
  o.dt_rank = 3;
  o.conv_bias = false;
  o.bias = true;
  return o;
}

// Written from the equations of selective_scan_ref and mamba_simple.py in the reference's
// (B, D, L) layout with einsums and an explicit zero-padded causal convolution; shares nothing
// with mamba.cc but the parameter names.
at::Tensor NaiveMamba(torch::nn::Module& m, const MambaOptions& o, const at::Tensor& hidden) {
  const at::Tensor w_in = Param(m, "in_proj.weight");
  const at::Tensor conv_w = Param(m, "conv1d.weight");
  const at::Tensor w_x = Param(m, "x_proj.weight");
  const at::Tensor w_dt = Param(m, "dt_proj.weight");
  const at::Tensor b_dt = Param(m, "dt_proj.bias");
  const at::Tensor a_log = Param(m, "A_log");
  const at::Tensor d = Param(m, "D");
  const at::Tensor w_out = Param(m, "out_proj.weight");
  const int64_t batch = hidden.size(0), length = hidden.size(1);
  const int64_t di = w_in.size(0) / 2, n = o.d_state, k = o.d_conv, r = w_dt.size(1);

  at::Tensor xz = at::einsum("bld,ed->bel", {hidden, w_in});  // (B, 2D, L)
  if (o.bias) xz = xz + Param(m, "in_proj.bias").view({1, -1, 1});
  const at::Tensor x = xz.narrow(1, 0, di), z = xz.narrow(1, di, di);

  const at::Tensor xpad = at::cat({at::zeros({batch, di, k - 1}), x}, 2);
  std::vector<at::Tensor> conv_out;
  for (int64_t t = 0; t < length; ++t) {
    at::Tensor c = at::einsum("bdj,dj->bd", {xpad.narrow(2, t, k), conv_w.select(1, 0)});
    if (o.conv_bias) c = c + Param(m, "conv1d.bias");
    conv_out.push_back(c);
  }
  const at::Tensor u = at::silu(at::stack(conv_out, 2));  // (B, D, L)

  const at::Tensor x_dbl = at::einsum("bdl,ed->ble", {u, w_x});
  const at::Tensor dt = x_dbl.narrow(2, 0, r);
  const at::Tensor bm = x_dbl.narrow(2, r, n).permute({0, 2, 1});      // (B, N, L)
  const at::Tensor cm = x_dbl.narrow(2, r + n, n).permute({0, 2, 1});  // (B, N, L)
  at::Tensor delta = at::einsum("blr,dr->bdl", {dt, w_dt});
  delta = at::softplus(delta + b_dt.view({-1, 1}));
  const at::Tensor a = -at::exp(a_log);
  const at::Tensor delta_a = at::exp(at::einsum("bdl,dn->bdln", {delta, a}));
  const at::Tensor delta_b_u = at::einsum("bdl,bnl,bdl->bdln", {delta, bm, u});
  at::Tensor state = at::zeros({batch, di, n});
  std::vector<at::Tensor> ys;
  for (int64_t i = 0; i < length; ++i) {
    state = delta_a.select(2, i) * state + delta_b_u.select(2, i);
    ys.push_back(at::einsum("bdn,bn->bd", {state, cm.select(2, i)}));
  }
  at::Tensor y = at::stack(ys, 2) + u * d.view({-1, 1});
  y = y * at::silu(z);
  at::Tensor out = at::einsum("bdl,md->blm", {y, w_out});
  if (o.bias) out = out + Param(m, "out_proj.bias");
  return out;
}

// float32 rounding grows with the magnitude of the outputs, so the 1e-5 bound is absolute for
// outputs up to 1 and relative above. Measured over the cases below: at most 3.3e-6 absolute
// (at max|y| 7.6) and 1.1e-6 relative to max(1, max|ref|): a margin of about 9.
constexpr double kTol = 1e-5;
double Tol(const at::Tensor& reference) {
  return kTol * std::max(1.0, reference.abs().max().item<double>());
}

TEST(Mamba, ForwardEqualsRepeatedStep) {
  struct Case {
    MambaOptions options;
    int64_t batch, length;
  };
  const std::vector<Case> cases = {{Small(), 1, 1},  {Small(), 2, 3},   {Small(), 3, 7},
                                   {Small(), 2, 16}, {Odd(), 2, 5},     {MambaOptions{}, 2, 8}};
  uint64_t seed = 100;
  for (const Case& c : cases) {
    Mamba m(c.options);
    Randomize(*m, seed++);
    const at::Tensor x = at::randn({c.batch, c.length, c.options.d_model});
    MambaState parallel;
    const at::Tensor y = m->Forward(x, &parallel);
    MambaState recurrent = m->ZeroState(c.batch);
    double diff = 0.0;
    for (int64_t t = 0; t < c.length; ++t) {
      diff = std::max(diff, MaxAbsDiff(m->Step(x.select(1, t), &recurrent), y.select(1, t)));
    }
    SCOPED_TRACE("d_model " + std::to_string(c.options.d_model) + " B " +
                 std::to_string(c.batch) + " L " + std::to_string(c.length));
    EXPECT_LT(diff, Tol(y));
    EXPECT_LT(MaxAbsDiff(parallel.conv, recurrent.conv), Tol(parallel.conv));
    EXPECT_LT(MaxAbsDiff(parallel.ssm, recurrent.ssm), Tol(parallel.ssm));
    // A scan that ignores its input would pass the comparisons above trivially (measured
    // max|y| 0.09 for B 1 L 1, 0.4 to 7.6 for the others).
    EXPECT_GT(y.abs().max().item<double>(), 0.01);
    EXPECT_GT(parallel.ssm.abs().max().item<double>(), 0.01);
  }
}

TEST(Mamba, SplitSequenceWithStateEqualsWholeSequence) {
  for (const MambaOptions& o : {Small(), Odd()}) {
    Mamba m(o);
    Randomize(*m, 7);
    const int64_t batch = 2, length = 9;
    const at::Tensor x = at::randn({batch, length, o.d_model});
    // A non-zero state before the sequence (as after an earlier window).
    const MambaState init{at::randn({batch, o.DInner(), o.d_conv}),
                          at::randn({batch, o.DInner(), o.d_state}) * 0.5};
    MambaState whole = init;
    const at::Tensor y = m->Forward(x, &whole);
    for (int64_t k : {1, 2, 3, 5, 8}) {
      MambaState split = init;
      const at::Tensor y1 = m->Forward(x.narrow(1, 0, k), &split);
      const at::Tensor y2 = m->Forward(x.narrow(1, k, length - k), &split);
      SCOPED_TRACE("split at " + std::to_string(k));
      EXPECT_LT(MaxAbsDiff(at::cat({y1, y2}, 1), y), Tol(y));
      EXPECT_LT(MaxAbsDiff(split.conv, whole.conv), Tol(whole.conv));
      EXPECT_LT(MaxAbsDiff(split.ssm, whole.ssm), Tol(whole.ssm));
    }
    // The incoming state matters (otherwise the split test could not fail).
    EXPECT_GT(MaxAbsDiff(m->Forward(x), y), 1e-3);
  }
}

TEST(Mamba, ForwardEqualsNaiveReference) {
  uint64_t seed = 300;
  for (const MambaOptions& o : {Small(), Odd(), MambaOptions{}}) {
    Mamba m(o);
    Randomize(*m, seed++);
    for (int64_t length : {1, 2, 6, 16}) {
      const at::Tensor x = at::randn({2, length, o.d_model});
      SCOPED_TRACE("d_model " + std::to_string(o.d_model) + " L " + std::to_string(length));
      const at::Tensor ref = NaiveMamba(*m, o, x);
      EXPECT_LT(MaxAbsDiff(m->Forward(x), ref), Tol(ref));
    }
  }
}

// d_model = d_inner = d_state = d_conv = dt_rank = 1 with chosen weights, computed by hand:
// x = z = v, u = silu(v), dt = softplus(log(e - 1)) = 1, A = -1, B = C = u, D = 0.5.
TEST(Mamba, HandComputedScalarCase) {
  MambaOptions o;
  o.d_model = 1;
  o.d_state = 1;
  o.d_conv = 1;
  o.expand = 1;
  o.dt_rank = 1;
  Mamba m(o);
  {
    torch::NoGradGuard no_grad;
    Param(*m, "in_proj.weight").fill_(1.0);
    Param(*m, "conv1d.weight").fill_(1.0);
    Param(*m, "conv1d.bias").fill_(0.0);
    Param(*m, "x_proj.weight").copy_(at::tensor({0.0f, 1.0f, 1.0f}).view({3, 1}));
    Param(*m, "dt_proj.weight").fill_(0.7);  // multiplies dt_raw = 0: no effect
    Param(*m, "dt_proj.bias").fill_(std::log(std::exp(1.0) - 1.0));
    Param(*m, "A_log").fill_(0.0);
    Param(*m, "D").fill_(0.5);
    Param(*m, "out_proj.weight").fill_(2.0);
  }
  const std::vector<double> v = {1.0, -0.5};
  auto silu = [](double a) { return a / (1.0 + std::exp(-a)); };
  double h = 0.0;
  std::vector<double> expected;
  for (double vi : v) {
    const double u = silu(vi);
    h = std::exp(-1.0) * h + 1.0 * u * u;  // dA h + dt B x
    expected.push_back(2.0 * (u * h + 0.5 * u) * silu(vi));
  }
  const at::Tensor y = m->Forward(at::tensor({1.0f, -0.5f}).view({1, 2, 1}));
  EXPECT_NEAR(y[0][0][0].item<double>(), expected[0], 1e-6);
  EXPECT_NEAR(y[0][1][0].item<double>(), expected[1], 1e-6);
  // By hand: u1 = silu(1) = 0.7310586, h1 = u1^2 = 0.5344466, y1 = 2 (u1 h1 + 0.5 u1) u1.
  EXPECT_NEAR(expected[0], 1.1057131, 1e-7);
  EXPECT_NEAR(expected[1], 0.0521861, 1e-7);
}

TEST(Mamba, GradientsReachEveryParameterInputAndState) {
  for (const MambaOptions& o : {Small(), Odd()}) {
    Mamba m(o);
    Randomize(*m, 11);
    const at::Tensor x = at::randn({2, 5, o.d_model}).requires_grad_(true);
    const at::Tensor conv0 = at::randn({2, o.DInner(), o.d_conv}).requires_grad_(true);
    const at::Tensor ssm0 = at::randn({2, o.DInner(), o.d_state}).requires_grad_(true);
    MambaState s{conv0, ssm0};
    const at::Tensor y = m->Forward(x, &s);
    (y.square().sum() + s.ssm.sum() + s.conv.sum()).backward();
    for (const auto& p : m->named_parameters()) {
      ASSERT_TRUE(p.value().grad().defined()) << p.key();
      EXPECT_GT(p.value().grad().abs().sum().item<double>(), 0.0) << p.key();
    }
    for (const at::Tensor& t : {x, conv0, ssm0}) {
      ASSERT_TRUE(t.grad().defined());
      EXPECT_GT(t.grad().abs().sum().item<double>(), 0.0);
    }

    // The recurrent form is differentiable too.
    m->zero_grad();
    MambaState r = m->ZeroState(2);
    at::Tensor loss = at::zeros({});
    for (int64_t t = 0; t < 3; ++t) loss = loss + m->Step(x.select(1, t).detach(), &r).square().sum();
    loss.backward();
    for (const auto& p : m->named_parameters()) {
      ASSERT_TRUE(p.value().grad().defined()) << p.key();
      EXPECT_GT(p.value().grad().abs().sum().item<double>(), 0.0) << p.key();
    }
  }
}

TEST(Mamba, OfficialParameterNamesShapesAndInitialisation) {
  at::manual_seed(1);
  const MambaOptions o;  // d_model 128: d_inner 256, dt_rank 8
  Mamba m(o);
  const std::map<std::string, std::vector<int64_t>> expected = {
      {"in_proj.weight", {512, 128}}, {"conv1d.weight", {256, 1, 4}}, {"conv1d.bias", {256}},
      {"x_proj.weight", {40, 256}},   {"dt_proj.weight", {256, 8}},   {"dt_proj.bias", {256}},
      {"A_log", {256, 16}},           {"D", {256}},                   {"out_proj.weight", {128, 256}}};
  std::map<std::string, std::vector<int64_t>> actual;
  for (const auto& p : m->named_parameters()) actual[p.key()] = p.value().sizes().vec();
  EXPECT_EQ(actual, expected);
  EXPECT_TRUE(m->named_buffers().is_empty());

  // softplus(dt_proj.bias) is the sampled dt: within [dt_min, dt_max] (floor 1e-4 < dt_min).
  const at::Tensor dt = at::softplus(Param(*m, "dt_proj.bias"));
  EXPECT_GE(dt.min().item<double>(), o.dt_min * (1 - 1e-5));
  EXPECT_LE(dt.max().item<double>(), o.dt_max * (1 + 1e-5));
  // Log-uniform: about half of the samples below the geometric mean sqrt(1e-3 * 0.1) = 0.01
  // (256 samples: the binomial standard deviation is 8, the bound is 5 sigma).
  const int64_t below = (dt < 0.01).sum().item<int64_t>();
  EXPECT_NEAR(static_cast<double>(below), 128.0, 40.0);
  const double bound = 1.0 / std::sqrt(8.0);
  EXPECT_LE(Param(*m, "dt_proj.weight").abs().max().item<double>(), bound);
  EXPECT_GT(Param(*m, "dt_proj.weight").abs().max().item<double>(), 0.9 * bound);
  // A = -(1..16) for every channel; D = 1.
  const at::Tensor a = -at::exp(Param(*m, "A_log"));
  EXPECT_TRUE(at::allclose(a, -at::arange(1, 17, at::kFloat).expand({256, 16}), 1e-6, 1e-6));
  EXPECT_TRUE(at::equal(Param(*m, "D"), at::ones({256})));
  EXPECT_EQ(Param(*m, "A_log").scalar_type(), at::kFloat);

  // bias=true adds in_proj.bias and out_proj.bias; conv_bias=false removes conv1d.bias.
  MambaOptions b;
  b.bias = true;
  b.conv_bias = false;
  Mamba mb(b);
  std::map<std::string, std::vector<int64_t>> with_bias = expected;
  with_bias.erase("conv1d.bias");
  with_bias["in_proj.bias"] = {512};
  with_bias["out_proj.bias"] = {128};
  actual.clear();
  for (const auto& p : mb->named_parameters()) actual[p.key()] = p.value().sizes().vec();
  EXPECT_EQ(actual, with_bias);
}

TEST(Mamba, OptionsCheck) {
  MambaOptions o;
  EXPECT_NO_THROW(o.Check());
  EXPECT_EQ(o.DtRank(), 8);
  o.d_model = 17;
  EXPECT_EQ(o.DtRank(), 2);  // ceil(17 / 16)
  auto bad = [](auto edit) {
    MambaOptions x;
    edit(x);
    EXPECT_THROW(x.Check(), UserError);
  };
  bad([](MambaOptions& x) { x.d_model = 0; });
  bad([](MambaOptions& x) { x.d_state = 0; });
  bad([](MambaOptions& x) { x.d_conv = 0; });
  bad([](MambaOptions& x) { x.expand = 0; });
  bad([](MambaOptions& x) { x.dt_rank = -1; });
  bad([](MambaOptions& x) { x.dt_min = 0.0; });
  bad([](MambaOptions& x) { x.dt_max = 1e-4; });  // < dt_min
  bad([](MambaOptions& x) { x.dt_init_floor = 0.0; });
  EXPECT_THROW(Mamba(Small())->Forward(at::randn({1, 0, 16})), std::logic_error);
}

}  // namespace
}  // namespace wsnerf
