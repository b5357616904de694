#include "ws_nerf/temporal_memory.h"

#include <gtest/gtest.h>

#include <torch/csrc/autograd/grad_mode.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <memory>
#include <vector>

#include "core/error.h"
#include "core/safetensors.h"

namespace wsnerf {
namespace {

TemporalMemoryOptions Small(int window, bool use_mamba = true) {
  TemporalMemoryOptions o;
  o.dim = 16;
  o.window = window;
  o.use_mamba = use_mamba;
  o.mamba.d_model = 16;
  o.mamba.d_state = 4;
  return o;
}

at::Tensor Param(torch::nn::Module& m, const std::string& name) {
  auto params = m.named_parameters();
  const at::Tensor* p = params.find(name);
  EXPECT_NE(p, nullptr) << name;
  return p != nullptr ? *p : at::Tensor();
}

std::shared_ptr<MambaImpl> MambaOf(TemporalMemoryImpl& memory) {
  return std::dynamic_pointer_cast<MambaImpl>(memory.named_children()["mamba"]);
}

// Moves the parameters away from the initialisation (dt larger, A and D random) so that the
// memory carries visibly from one step to the next.
void Randomize(torch::nn::Module& m, uint64_t seed) {
  at::manual_seed(seed);
  torch::NoGradGuard no_grad;
  for (auto& item : m.named_parameters()) {
    at::Tensor p = item.value();
    if (item.key() == "mamba.A_log") {
      p.copy_(at::randn_like(p) * 0.5 - 1.0);
    } else if (item.key() == "mamba.dt_proj.bias") {
      p.copy_(at::randn_like(p) * 0.5);
    } else if (p.dim() == 1) {
      p.copy_(at::randn_like(p) * 0.5);
    } else {
      p.copy_(at::randn_like(p) * (1.0 / std::sqrt(static_cast<double>(p.size(-1)))));
    }
  }
}

std::vector<at::Tensor> Observations(int64_t count, int64_t dim, uint64_t seed) {
  at::manual_seed(seed);
  std::vector<at::Tensor> out;
  for (int64_t i = 0; i < count; ++i) out.push_back(at::randn({1, dim}));
  return out;
}

struct GateChain {
  std::vector<at::Tensor> outputs;  // H_t
  std::vector<at::Tensor> gates;    // g_t
};

// The gate equations applied to given Mamba outputs h_t, from H_0 = 0.
GateChain ApplyGate(torch::nn::Module& memory, const std::vector<at::Tensor>& h) {
  const at::Tensor w_g = Param(memory, "w_g.weight"), b_g = Param(memory, "w_g.bias");
  const at::Tensor w_o = Param(memory, "w_o.weight"), w_h = Param(memory, "w_h.weight");
  GateChain chain;
  at::Tensor previous = at::zeros_like(h[0]);
  for (const at::Tensor& ht : h) {
    const at::Tensor g = at::sigmoid(at::matmul(at::cat({ht, previous}, 1), w_g.t()) + b_g);
    previous = g * at::tanh(at::matmul(ht, w_o.t())) +
               (1 - g) * at::tanh(at::matmul(previous, w_h.t()));
    chain.outputs.push_back(previous);
    chain.gates.push_back(g);
  }
  return chain;
}

double MaxAbsDiff(const at::Tensor& a, const at::Tensor& b) {
  return (a - b).abs().max().item<double>();
}

TEST(TemporalMemory, NoMambaIsTanhOfProjectionExactly) {
  TemporalMemory memory(Small(8, /*use_mamba=*/false));
  Randomize(*memory, 1);
  // The ablation owns only W_o (no Mamba, no gate, no W_h).
  std::vector<std::string> names;
  for (const auto& p : memory->named_parameters()) names.push_back(p.key());
  EXPECT_EQ(names, std::vector<std::string>{"w_o.weight"});
  const at::Tensor w_o = Param(*memory, "w_o.weight");
  for (const at::Tensor& o : Observations(5, 16, 2)) {
    const at::Tensor out = memory->Update(o);
    EXPECT_TRUE(at::equal(out, at::tanh(at::linear(o, w_o))));
    EXPECT_EQ(memory->last_gate_mean(), 1.0);
  }
}

// window 1: each Update is one recurrent Mamba step from the state after all earlier
// observations, so H_t equals the Step chain followed by the gate (measured diff ~1e-7).
TEST(TemporalMemory, WindowOneEqualsRecurrentStepChain) {
  TemporalMemory memory(Small(1));
  Randomize(*memory, 3);
  const std::vector<at::Tensor> obs = Observations(10, 16, 4);
  std::vector<at::Tensor> h;
  {
    torch::NoGradGuard no_grad;
    MambaState state = MambaOf(*memory)->ZeroState(1);
    for (const at::Tensor& o : obs) h.push_back(MambaOf(*memory)->Step(o, &state));
  }
  const GateChain expected = ApplyGate(*memory, h);
  for (size_t t = 0; t < obs.size(); ++t) {
    const at::Tensor out = memory->Update(obs[t]);
    EXPECT_LT(MaxAbsDiff(out, expected.outputs[t]), 1e-5) << "t " << t;
    EXPECT_NEAR(memory->last_gate_mean(), expected.gates[t].mean().item<double>(), 1e-6);
  }
  EXPECT_EQ(memory->steps(), 10);
}

// Detaching changes gradients only: the window's values equal a Mamba run over the whole
// history, and the gate lies strictly inside (0, 1).
TEST(TemporalMemory, SlidingWindowMatchesWholeHistoryAndGateInOpenInterval) {
  for (int window : {2, 3, 8}) {
    TemporalMemory memory(Small(window));
    Randomize(*memory, 5 + window);
    const std::vector<at::Tensor> obs = Observations(12, 16, 6);
    std::vector<at::Tensor> h;
    {
      torch::NoGradGuard no_grad;
      const at::Tensor all = MambaOf(*memory)->Forward(at::stack(obs, 1));
      for (int64_t t = 0; t < all.size(1); ++t) h.push_back(all.select(1, t));
    }
    const GateChain expected = ApplyGate(*memory, h);
    for (size_t t = 0; t < obs.size(); ++t) {
      const at::Tensor out = memory->Update(obs[t]);
      SCOPED_TRACE("window " + std::to_string(window) + " t " + std::to_string(t));
      EXPECT_LT(MaxAbsDiff(out, expected.outputs[t]), 1e-5);
      const at::Tensor g = expected.gates[t];
      EXPECT_TRUE(((g > 0) & (g < 1)).all().item<bool>());
      EXPECT_GT(memory->last_gate_mean(), 0.0);
      EXPECT_LT(memory->last_gate_mean(), 1.0);
      EXPECT_NEAR(memory->last_gate_mean(), g.mean().item<double>(), 1e-6);
    }
    // H carries memory: the same observation after a different history gives another H.
    TemporalMemory fresh(Small(window));
    {
      torch::NoGradGuard no_grad;
      for (const auto& p : memory->named_parameters()) Param(*fresh, p.key()).copy_(p.value());
    }
    EXPECT_GT(MaxAbsDiff(fresh->Update(obs.back()), expected.outputs.back()), 1e-3);
  }
}

TEST(TemporalMemory, StateRoundTripContinuesBitIdentically) {
  for (const TemporalMemoryOptions& o : {Small(3), Small(1), Small(3, false)}) {
    TemporalMemory a(o);
    Randomize(*a, 9);
    const std::vector<at::Tensor> obs = Observations(11, 16, 10);
    for (int t = 0; t < 5; ++t) a->Update(obs[t]);
    // Through the checkpoint file format, as the lead stores it.
    const SafetensorsFile file = ParseSafetensors(SerializeSafetensors(a->State()), "memory");
    if (o.use_mamba) {
      EXPECT_EQ(file.tensors.at("window_observations").size(0), o.window - 1);
    }

    TemporalMemory b(o);  // different initialisation, then a's parameters
    {
      torch::NoGradGuard no_grad;
      for (const auto& p : a->named_parameters()) Param(*b, p.key()).copy_(p.value());
    }
    b->LoadState(file.tensors);
    EXPECT_EQ(b->steps(), 5);
    EXPECT_EQ(b->last_gate_mean(), a->last_gate_mean());
    at::Tensor first_resumed;
    for (int t = 5; t < 11; ++t) {
      const at::Tensor ya = a->Update(obs[t]);
      const at::Tensor yb = b->Update(obs[t]);
      if (t == 5) first_resumed = yb;
      EXPECT_TRUE(at::equal(ya, yb)) << "window " << o.window << " t " << t;
      EXPECT_EQ(a->last_gate_mean(), b->last_gate_mean());
    }

    // Without the state the continuation differs (so the comparison above can fail).
    if (o.use_mamba) {
      TemporalMemory c(o);
      {
        torch::NoGradGuard no_grad;
        for (const auto& p : a->named_parameters()) Param(*c, p.key()).copy_(p.value());
      }
      EXPECT_GT(MaxAbsDiff(c->Update(obs[5]), first_resumed), 1e-3);
    }
  }
}

TEST(TemporalMemory, LoadStateValidates) {
  TemporalMemory memory(Small(3));
  for (const at::Tensor& o : Observations(4, 16, 12)) memory->Update(o);
  const std::map<std::string, at::Tensor> good = memory->State();
  ASSERT_EQ(good.size(), 6u);
  EXPECT_NO_THROW(memory->LoadState(good));

  auto expect_bad = [&](auto edit) {
    std::map<std::string, at::Tensor> s = good;
    for (auto& [k, v] : s) v = v.clone();
    edit(s);
    TemporalMemory target(Small(3));
    EXPECT_THROW(target->LoadState(s), UserError);
    EXPECT_EQ(target->steps(), 0);  // nothing committed
  };
  expect_bad([](auto& s) { s.erase("window_start_ssm"); });
  expect_bad([](auto& s) { s["extra"] = at::zeros({1}); });
  expect_bad([](auto& s) { s["previous_output"] = at::zeros({1, 15}); });
  expect_bad([](auto& s) { s["window_observations"] = at::zeros({1, 16}); });  // steps 4 -> 2
  expect_bad([](auto& s) { s["window_start_conv"] = at::zeros({1, 32, 3}); });
  expect_bad([](auto& s) { s["steps"] = at::full({1}, -1, at::kLong); });
  expect_bad([](auto& s) { s["steps"] = at::full({1}, 4.0, at::kFloat); });
  expect_bad([](auto& s) { s["last_gate_mean"] = at::full({1}, 1.5, at::kDouble); });
  expect_bad([](auto& s) { s["previous_output"][0][3] = std::nan(""); });
  // A no-mamba memory refuses the Mamba keys.
  EXPECT_THROW(TemporalMemory(Small(3, false))->LoadState(good), UserError);
}

TEST(TemporalMemory, GradientReachesCurrentObservationOnly) {
  for (int window : {1, 3}) {
    TemporalMemory memory(Small(window));
    Randomize(*memory, 13);
    std::vector<at::Tensor> obs = Observations(4, 16, 14);
    for (at::Tensor& o : obs) o.requires_grad_(true);
    at::Tensor out;
    for (const at::Tensor& o : obs) out = memory->Update(o);
    out.square().sum().backward();
    ASSERT_TRUE(obs.back().grad().defined());
    EXPECT_GT(obs.back().grad().abs().sum().item<double>(), 0.0);
    for (size_t t = 0; t + 1 < obs.size(); ++t) {
      EXPECT_FALSE(obs[t].grad().defined()) << "window " << window << " observation " << t;
    }
    for (const auto& p : memory->named_parameters()) {
      ASSERT_TRUE(p.value().grad().defined()) << p.key();
      EXPECT_GT(p.value().grad().abs().sum().item<double>(), 0.0) << p.key();
    }
  }
}

TEST(TemporalMemory, OptionsCheck) {
  EXPECT_NO_THROW(TemporalMemoryOptions{}.Check());
  TemporalMemoryOptions o;
  o.dim = 64;  // mamba.d_model still 128
  EXPECT_THROW(o.Check(), UserError);
  o.use_mamba = false;  // the ablation has no Mamba to agree with
  EXPECT_NO_THROW(o.Check());
  o = TemporalMemoryOptions{};
  o.window = 0;
  EXPECT_THROW(o.Check(), UserError);
  o = TemporalMemoryOptions{};
  o.mamba.d_state = 0;
  EXPECT_THROW(o.Check(), UserError);
}

// Timing of one Update at the paper's size (dim 128, window 8), with the graph recorded as in
// training, and with its backward: medians of wall time and of this thread's CPU time (the CPU
// time is robust to other processes on a shared machine; CPU autograd runs on the caller's
// thread). Run by hand:
//   wsnerf_mamba_test --gtest_also_run_disabled_tests --gtest_filter='*UpdateTiming*'
TEST(TemporalMemory, DISABLED_UpdateTiming) {
  TemporalMemory memory(TemporalMemoryOptions{});
  const std::vector<at::Tensor> obs = Observations(64, 128, 15);
  auto cpu_ms = [] {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
  };
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  for (bool backward : {false, true}) {
    std::vector<double> wall, cpu;
    for (int i = 0; i < 520; ++i) {
      const at::Tensor o = obs[i % obs.size()].clone().requires_grad_(true);
      const auto start = std::chrono::steady_clock::now();
      const double cpu_start = cpu_ms();
      at::Tensor out = memory->Update(o);
      if (backward) out.sum().backward();
      const double cpu_end = cpu_ms();
      const auto end = std::chrono::steady_clock::now();
      if (i < 20) continue;  // warm-up
      wall.push_back(std::chrono::duration<double, std::milli>(end - start).count());
      cpu.push_back(cpu_end - cpu_start);
    }
    std::printf("TemporalMemory::Update dim 128 window 8%s (%d threads): wall %.3f ms, cpu %.3f ms\n",
                backward ? " + backward" : "", at::get_num_threads(), median(wall), median(cpu));
    EXPECT_GT(median(cpu), 0.0);
  }
}

}  // namespace
}  // namespace wsnerf
