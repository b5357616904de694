#include "ws_nerf/mamba.h"

#include "core/error.h"

#include <torch/csrc/autograd/grad_mode.h>

#include <cmath>

namespace wsnerf {

void MambaOptions::Check() const {
  WSNERF_USER_CHECK(d_model >= 1 && d_model <= 8192, "mamba.d_model must be in [1, 8192], got ",
                    d_model);
  WSNERF_USER_CHECK(d_state >= 1 && d_state <= 1024, "mamba.d_state must be in [1, 1024], got ",
                    d_state);
  WSNERF_USER_CHECK(d_conv >= 1 && d_conv <= 64, "mamba.d_conv must be in [1, 64], got ", d_conv);
  WSNERF_USER_CHECK(expand >= 1 && expand <= 16, "mamba.expand must be in [1, 16], got ", expand);
  WSNERF_USER_CHECK(dt_rank >= 0 && dt_rank <= 8192,
                    "mamba.dt_rank must be in [0, 8192] (0 = ceil(d_model / 16)), got ", dt_rank);
  WSNERF_USER_CHECK(std::isfinite(dt_min) && std::isfinite(dt_max) && dt_min > 0.0 &&
                        dt_min <= dt_max,
                    "mamba.dt_min and mamba.dt_max must be finite with 0 < dt_min <= dt_max, got ",
                    dt_min, " and ", dt_max);
  WSNERF_USER_CHECK(std::isfinite(dt_init_floor) && dt_init_floor > 0.0,
                    "mamba.dt_init_floor must be finite and > 0, got ", dt_init_floor);
}

MambaImpl::MambaImpl(const MambaOptions& options) : options_(options) {
  options_.Check();
  d_inner_ = options_.DInner();
  dt_rank_ = options_.DtRank();
  const int64_t n = options_.d_state;
  // Registration order and defaults follow mamba_simple.py (nn.Linear / nn.Conv1d default
  // initialisation: kaiming_uniform(a=sqrt(5)) weights, uniform(+-1/sqrt(fan_in)) biases).
  in_proj_ = register_module(
      "in_proj",
      torch::nn::Linear(torch::nn::LinearOptions(options_.d_model, 2 * d_inner_).bias(options_.bias)));
  // Padding is applied by hand (the history comes from the state), so the module's own padding
  // is 0; it only owns the depthwise weight [d_inner, 1, d_conv] and the bias.
  conv1d_ = register_module(
      "conv1d", torch::nn::Conv1d(torch::nn::Conv1dOptions(d_inner_, d_inner_, options_.d_conv)
                                      .groups(d_inner_)
                                      .bias(options_.conv_bias)));
  x_proj_ = register_module(
      "x_proj", torch::nn::Linear(torch::nn::LinearOptions(d_inner_, dt_rank_ + 2 * n).bias(false)));
  dt_proj_ = register_module(
      "dt_proj", torch::nn::Linear(torch::nn::LinearOptions(dt_rank_, d_inner_).bias(true)));
  {
    torch::NoGradGuard no_grad;
    // dt_init="random", dt_scale=1: keeps the variance of dt_proj's output at initialisation.
    const double std = 1.0 / std::sqrt(static_cast<double>(dt_rank_));
    dt_proj_->weight.uniform_(-std, std);
    // softplus(bias) is then a log-uniform dt in [dt_min, dt_max]: bias = softplus^-1(dt).
    const double log_min = std::log(options_.dt_min), log_max = std::log(options_.dt_max);
    at::Tensor dt = at::exp(at::rand({d_inner_}, dt_proj_->bias.options()) * (log_max - log_min) +
                            log_min)
                        .clamp_min(options_.dt_init_floor);
    dt_proj_->bias.copy_(dt + at::log(-at::expm1(-dt)));
  }
  // S4D-real: A = -(1..N) for every channel, stored as its log so that A stays negative.
  a_log_ = register_parameter(
      "A_log", at::log(at::arange(1, n + 1, at::kFloat)).repeat({d_inner_, 1}).contiguous());
  d_ = register_parameter("D", at::ones({d_inner_}, at::kFloat));
  out_proj_ = register_module(
      "out_proj",
      torch::nn::Linear(torch::nn::LinearOptions(d_inner_, options_.d_model).bias(options_.bias)));
}

MambaState MambaImpl::ZeroState(int64_t batch) const {
  const auto opts = in_proj_->weight.options();
  return {at::zeros({batch, d_inner_, options_.d_conv}, opts),
          at::zeros({batch, d_inner_, options_.d_state}, opts)};
}

MambaState MambaImpl::Materialize(const MambaState* state, int64_t batch) const {
  MambaState zeros = ZeroState(batch);
  MambaState s;
  s.conv = state != nullptr && state->conv.defined() ? state->conv : zeros.conv;
  s.ssm = state != nullptr && state->ssm.defined() ? state->ssm : zeros.ssm;
  WSNERF_CHECK(s.conv.sizes() == zeros.conv.sizes(), "Mamba conv state must be [", batch, ",",
               d_inner_, ",", options_.d_conv, "], got ", s.conv.sizes());
  WSNERF_CHECK(s.ssm.sizes() == zeros.ssm.sizes(), "Mamba ssm state must be [", batch, ",",
               d_inner_, ",", options_.d_state, "], got ", s.ssm.sizes());
  return s;
}

at::Tensor MambaImpl::Forward(const at::Tensor& x, MambaState* state) {
  WSNERF_CHECK(x.dim() == 3 && x.size(1) >= 1 && x.size(2) == options_.d_model,
               "Mamba::Forward expects [B, L >= 1, ", options_.d_model, "], got ", x.sizes());
  const int64_t batch = x.size(0), length = x.size(1), k = options_.d_conv;
  const MambaState s = Materialize(state, batch);

  const std::vector<at::Tensor> xz = in_proj_->forward(x).chunk(2, -1);
  const at::Tensor x_pre = xz[0].transpose(1, 2);  // [B, d_inner, L]
  const at::Tensor z = xz[1];                      // [B, L, d_inner]
  // Causal conv: the k-1 inputs before the sequence (zeros at its very start, as the
  // reference's left padding) are prepended, so a split sequence convolves like a whole one.
  const at::Tensor history = at::cat({s.conv.narrow(2, 1, k - 1), x_pre}, 2);
  // Depthwise conv as a sliding window (unfold) times the kernel: the same sums as conv1d with
  // groups = d_inner, with a cheaper CPU backward at our sizes (TemporalMemory Update + backward,
  // dim 128, window 8: 1.8 ms CPU against 2.2-3.0 ms with grouped conv1d).
  at::Tensor conv = (history.unfold(2, k, 1) * conv1d_->weight).sum(-1);  // [B, d_inner, L]
  if (conv1d_->bias.defined()) conv = conv + conv1d_->bias.unsqueeze(-1);
  const at::Tensor u = at::silu(conv).transpose(1, 2);  // [B, L, d_inner]

  const std::vector<at::Tensor> dbc =
      x_proj_->forward(u).split_with_sizes({dt_rank_, options_.d_state, options_.d_state}, -1);
  // delta_softplus=True with delta_bias = dt_proj.bias (softplus(beta 1, threshold 20)).
  const at::Tensor dt = at::softplus(dt_proj_->forward(dbc[0]));  // [B, L, d_inner]
  const at::Tensor a = -at::exp(a_log_);                           // [d_inner, N]
  const at::Tensor da = at::exp(dt.unsqueeze(-1) * a);             // ZOH for A: [B, L, d_inner, N]
  const at::Tensor dbu = (dt * u).unsqueeze(-1) * dbc[1].unsqueeze(2);  // Euler for B

  // Sequential scan, as the reference's loop (our windows are short: L <= 16).
  // unbind, not select: the backward of L selects builds L full-size zero tensors (measured:
  // Update + backward 6-7 ms CPU with select, 1.8 ms with unbind).
  const std::vector<at::Tensor> da_t = da.unbind(1), dbu_t = dbu.unbind(1);
  at::Tensor h = s.ssm;
  std::vector<at::Tensor> hs;
  hs.reserve(length);
  for (int64_t i = 0; i < length; ++i) {
    h = da_t[i] * h + dbu_t[i];
    hs.push_back(h);
  }
  at::Tensor y = (at::stack(hs, 1) * dbc[2].unsqueeze(2)).sum(-1);  // C.h: [B, L, d_inner]
  y = (y + u * d_) * at::silu(z);

  if (state != nullptr) {
    // The last k pre-conv inputs, zero-padded on the left when the total history is shorter.
    state->conv = at::cat({s.conv, x_pre}, 2).narrow(2, length, k);
    state->ssm = h;
  }
  return out_proj_->forward(y);
}

at::Tensor MambaImpl::Step(const at::Tensor& x, MambaState* state) {
  WSNERF_CHECK(state != nullptr, "Mamba::Step needs a state");
  WSNERF_CHECK(x.dim() == 2 && x.size(1) == options_.d_model, "Mamba::Step expects [B, ",
               options_.d_model, "], got ", x.sizes());
  const int64_t k = options_.d_conv;
  const MambaState s = Materialize(state, x.size(0));

  const std::vector<at::Tensor> xz = in_proj_->forward(x).chunk(2, -1);
  // roll(-1) then write the newest input in the last column.
  const at::Tensor conv = at::cat({s.conv.narrow(2, 1, k - 1), xz[0].unsqueeze(-1)}, 2);
  at::Tensor u = (conv * conv1d_->weight.squeeze(1)).sum(-1);
  if (conv1d_->bias.defined()) u = u + conv1d_->bias;
  u = at::silu(u);  // [B, d_inner]

  const std::vector<at::Tensor> dbc =
      x_proj_->forward(u).split_with_sizes({dt_rank_, options_.d_state, options_.d_state}, -1);
  const at::Tensor dt = at::softplus(dt_proj_->forward(dbc[0]));  // [B, d_inner]
  const at::Tensor a = -at::exp(a_log_);
  const at::Tensor da = at::exp(dt.unsqueeze(-1) * a);
  const at::Tensor db = dt.unsqueeze(-1) * dbc[1].unsqueeze(1);
  const at::Tensor ssm = s.ssm * da + u.unsqueeze(-1) * db;
  at::Tensor y = (ssm * dbc[2].unsqueeze(1)).sum(-1) + d_ * u;
  y = y * at::silu(xz[1]);

  state->conv = conv;
  state->ssm = ssm;
  return out_proj_->forward(y);
}

}  // namespace wsnerf
