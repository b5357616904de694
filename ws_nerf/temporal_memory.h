#pragma once
// The controller's temporal memory (SPEC 6 "Temporal memory", paper Sec. III-C): one Mamba block
// over a sliding window of the observer's outputs O_t, then the adaptive gate
//   g_t = sigmoid(W_g [h_t, H_{t-1}] + b_g),
//   H_t = g_t * tanh(W_o h_t) + (1 - g_t) * tanh(W_h H_{t-1}),   H_0 = 0.
// W_o and W_h have no bias (the paper's equation has none; b_g is the gate's only bias).
//
// Truncated backpropagation: the gradient of H_t reaches O_t (and through it the observer) and
// all memory parameters, but no earlier observation and no earlier H: observations before the
// current one, the Mamba state at the window start and H_{t-1} are kept detached.

#include "ws_nerf/mamba.h"

#include <ATen/ATen.h>
#include <torch/nn/module.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include <cstdint>
#include <deque>
#include <map>
#include <string>

namespace wsnerf {

struct TemporalMemoryOptions {
  // d = d_model: the size of O_t, h_t and H_t (mamba.d_model must equal it).
  int dim = 128;
  // Mamba runs over the last `window` observations from the detached state at the window's
  // start (1 = pure recurrent step).
  int window = 8;
  // false: the no-mamba ablation, h_t = O_t and H_t = tanh(W_o O_t) (no gate, no memory).
  bool use_mamba = true;
  MambaOptions mamba;

  void Check() const;
};

class TemporalMemoryImpl : public torch::nn::Module {
 public:
  explicit TemporalMemoryImpl(const TemporalMemoryOptions& options);

  // Appends O_t ([1,dim], may carry gradient from the observer) and returns H_t ([1,dim]):
  // Mamba over the window of the last `window` observations (earlier ones detached, stored
  // as tensors) starting from the detached Mamba state at the window's start; h_t = the
  // last output; g_t = sigmoid(W_g [h_t, H_{t-1}] + b_g);
  // H_t = g_t * tanh(W_o h_t) + (1 - g_t) * tanh(W_h H_{t-1}); H_0 = 0 (H_{t-1} detached).
  at::Tensor Update(const at::Tensor& observation);
  // Mean of g_t at the last Update (telemetry); 1 in the no-mamba ablation (H_t takes only the
  // current observation), 0 before the first Update.
  double last_gate_mean() const { return last_gate_mean_; }
  // Number of Updates so far.
  int64_t steps() const { return steps_; }

  // Everything needed to resume bit-identically (observation window, state at the window
  // start, H_{t-1}, counters) as named tensors; parameters are NOT included (the lead
  // checkpoints the module parameters and the optimizer separately). CPU tensors:
  //   "steps" int64 [1], "last_gate_mean" float64 [1], "previous_output" [1,dim] (H_{t-1});
  //   with use_mamba also "window_observations" [n,dim] (n = min(steps, window-1), oldest
  //   first), "window_start_conv" [1,d_inner,d_conv], "window_start_ssm" [1,d_inner,d_state].
  std::map<std::string, at::Tensor> State() const;
  // Validates keys, shapes, dtypes and finiteness (UserError naming the key) before changing
  // anything.
  void LoadState(const std::map<std::string, at::Tensor>& state);

  const TemporalMemoryOptions& options() const { return options_; }

 private:
  at::TensorOptions ParamOptions() const;

  TemporalMemoryOptions options_;
  Mamba mamba_{nullptr};
  torch::nn::Linear w_g_{nullptr};  // [h_t, H_{t-1}] -> gate logits (with b_g)
  torch::nn::Linear w_o_{nullptr};  // h_t -> candidate (no bias)
  torch::nn::Linear w_h_{nullptr};  // H_{t-1} -> carried state (no bias)

  // The last window-1 observations (detached, oldest first): the next window is them + O_{t+1}.
  std::deque<at::Tensor> window_;
  // Detached Mamba state just before window_.front() (zeros at the sequence start).
  MambaState window_start_;
  at::Tensor previous_output_;  // H_{t-1}, detached
  int64_t steps_ = 0;
  double last_gate_mean_ = 0.0;
};
TORCH_MODULE(TemporalMemory);

}  // namespace wsnerf
