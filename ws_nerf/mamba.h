#pragma once
// One Mamba-1 block (the `Mamba` mixer of state-spaces/mamba, mamba_simple.py) with the exact
// semantics of its reference path: in_proj -> (x, z), causal depthwise conv1d, SiLU, x_proj ->
// (dt, B, C), dt = softplus(dt_proj(dt)), selective scan (selective_scan_ref: ZOH for A, Euler
// for B), y = C.h + D*x, y *= SiLU(z), out_proj (notes/architectures.md 1). Parameter names and
// shapes are the official ones, so a mixer's tensors from an official checkpoint load by name.
//
// Two forms with the same result: Forward (a sequence, sequential scan inside: our windows are
// short) and Step (one token, the recurrent form of Mamba.step). Both are differentiable.

#include <ATen/ATen.h>
#include <torch/nn/module.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include <cstdint>

namespace wsnerf {

struct MambaOptions {
  // Model width (the token size going in and out).
  int d_model = 128;
  // SSM state size N per channel.
  int d_state = 16;
  // Kernel size of the causal depthwise convolution.
  int d_conv = 4;
  // d_inner = expand * d_model channels inside the block.
  int expand = 2;
  // Rank of the dt projection; 0 = ceil(d_model / 16) (the reference's "auto").
  int dt_rank = 0;
  // Initial dt is log-uniform in [dt_min, dt_max], clamped below at dt_init_floor (reference
  // defaults), so that softplus(dt_proj.bias) starts in that range.
  double dt_min = 1e-3, dt_max = 0.1, dt_init_floor = 1e-4;
  // conv1d has a bias; in_proj and out_proj have biases (reference defaults: true, false).
  bool conv_bias = true, bias = false;

  int DInner() const { return expand * d_model; }
  int DtRank() const { return dt_rank > 0 ? dt_rank : (d_model + 15) / 16; }
  void Check() const;
};

// Recurrent state of one block. conv: the last d_conv pre-convolution inputs
// [B, d_inner, d_conv] (oldest first, zeros before the sequence start); ssm: the scan state
// [B, d_inner, d_state]. Undefined tensors mean zeros.
struct MambaState {
  at::Tensor conv;
  at::Tensor ssm;
};

class MambaImpl : public torch::nn::Module {
 public:
  explicit MambaImpl(const MambaOptions& options = {});

  // Parallel form over a sequence [B,L,d_model] (L >= 1) -> [B,L,d_model]. `state`
  // (optional): in = state before the sequence (undefined tensors = zeros: conv history and ssm
  // state), out = state after it, so Forward(x[0:k]) then Forward(x[k:]) == Forward(x).
  at::Tensor Forward(const at::Tensor& x, MambaState* state = nullptr);
  // Recurrent form: one token [B,d_model] -> [B,d_model], updating `state` in place (its
  // tensors are replaced, not written into, so that autograd sees every step).
  at::Tensor Step(const at::Tensor& x, MambaState* state);
  // Zeros of the parameters' dtype and device.
  MambaState ZeroState(int64_t batch) const;

  const MambaOptions& options() const { return options_; }

 private:
  // The state's tensors, zeros where undefined, checked against the batch size.
  MambaState Materialize(const MambaState* state, int64_t batch) const;

  MambaOptions options_;
  int64_t d_inner_ = 0;
  int64_t dt_rank_ = 0;
  torch::nn::Linear in_proj_{nullptr};
  torch::nn::Conv1d conv1d_{nullptr};
  torch::nn::Linear x_proj_{nullptr};
  torch::nn::Linear dt_proj_{nullptr};
  at::Tensor a_log_;  // registered as "A_log" [d_inner, d_state]
  at::Tensor d_;      // registered as "D" [d_inner]
  torch::nn::Linear out_proj_{nullptr};
};
TORCH_MODULE(Mamba);

}  // namespace wsnerf
