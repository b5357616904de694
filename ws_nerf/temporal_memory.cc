#include "ws_nerf/temporal_memory.h"

#include "core/error.h"

#include <torch/csrc/autograd/grad_mode.h>

#include <algorithm>
#include <set>
#include <vector>

namespace wsnerf {
namespace {

constexpr char kSteps[] = "steps";
constexpr char kLastGateMean[] = "last_gate_mean";
constexpr char kPreviousOutput[] = "previous_output";
constexpr char kWindowObservations[] = "window_observations";
constexpr char kWindowStartConv[] = "window_start_conv";
constexpr char kWindowStartSsm[] = "window_start_ssm";

at::Tensor ToCpu(const at::Tensor& t) { return t.detach().to(at::kCPU).clone(); }

// The named tensor, checked for shape and a floating dtype and finite values.
const at::Tensor& GetFloat(const std::map<std::string, at::Tensor>& state, const std::string& key,
                           at::IntArrayRef shape) {
  const at::Tensor& t = state.at(key);
  WSNERF_USER_CHECK(t.defined() && t.sizes() == shape, "temporal memory state '", key,
                    "' must have shape ", shape, ", got ",
                    t.defined() ? t.sizes() : at::IntArrayRef{});
  WSNERF_USER_CHECK(at::isFloatingType(t.scalar_type()), "temporal memory state '", key,
                    "' must be floating point, got ", t.scalar_type());
  WSNERF_USER_CHECK(t.numel() == 0 || at::isfinite(t).all().item<bool>(),
                    "temporal memory state '", key, "' has non-finite values");
  return t;
}

}  // namespace

void TemporalMemoryOptions::Check() const {
  WSNERF_USER_CHECK(dim >= 1 && dim <= 8192, "temporal_memory.dim must be in [1, 8192], got ",
                    dim);
  WSNERF_USER_CHECK(window >= 1 && window <= 256,
                    "temporal_memory.window must be in [1, 256] (1 = recurrent), got ", window);
  if (use_mamba) {
    mamba.Check();
    WSNERF_USER_CHECK(mamba.d_model == dim, "temporal_memory.mamba.d_model (", mamba.d_model,
                      ") must equal temporal_memory.dim (", dim, ")");
  }
}

TemporalMemoryImpl::TemporalMemoryImpl(const TemporalMemoryOptions& options)
    : options_(options) {
  options_.Check();
  const int64_t d = options_.dim;
  if (options_.use_mamba) {
    mamba_ = register_module("mamba", Mamba(options_.mamba));
    w_g_ = register_module("w_g", torch::nn::Linear(torch::nn::LinearOptions(2 * d, d)));
    w_h_ = register_module("w_h", torch::nn::Linear(torch::nn::LinearOptions(d, d).bias(false)));
  }
  w_o_ = register_module("w_o", torch::nn::Linear(torch::nn::LinearOptions(d, d).bias(false)));
  // Materialised zeros (not undefined tensors) so that a resumed module runs the very same ops.
  previous_output_ = at::zeros({1, d}, ParamOptions());
  if (options_.use_mamba) window_start_ = mamba_->ZeroState(1);
}

at::TensorOptions TemporalMemoryImpl::ParamOptions() const {
  return at::TensorOptions().dtype(w_o_->weight.scalar_type()).device(w_o_->weight.device());
}

at::Tensor TemporalMemoryImpl::Update(const at::Tensor& observation) {
  WSNERF_CHECK(observation.dim() == 2 && observation.size(0) == 1 &&
                   observation.size(1) == options_.dim,
               "TemporalMemory::Update expects [1, ", options_.dim, "], got ",
               observation.sizes());
  // The stored tensors follow the parameters when the module is moved to another device.
  const at::TensorOptions opts = ParamOptions();
  const at::Tensor obs = observation.to(opts);
  const at::Tensor previous = previous_output_.to(opts);

  at::Tensor out;
  if (options_.use_mamba) {
    std::vector<at::Tensor> sequence;
    sequence.reserve(window_.size() + 1);
    for (const at::Tensor& o : window_) sequence.push_back(o.to(opts));
    sequence.push_back(obs);
    const MambaState start{window_start_.conv.to(opts), window_start_.ssm.to(opts)};
    MambaState end = start;
    const at::Tensor outputs = mamba_->Forward(at::stack(sequence, 1), &end);  // [1, L, d]
    const at::Tensor h = outputs.select(1, outputs.size(1) - 1);

    const at::Tensor g = at::sigmoid(w_g_->forward(at::cat({h, previous}, 1)));
    out = g * at::tanh(w_o_->forward(h)) + (1.0 - g) * at::tanh(w_h_->forward(previous));
    last_gate_mean_ = g.detach().mean().item<double>();

    // Slide the window: keep the last window-1 observations and move the start state past the
    // one that leaves.
    // A copy: the caller may reuse its tensor's storage for the next observation.
    window_.push_back(obs.detach().clone());
    if (static_cast<int>(window_.size()) > options_.window - 1) {
      const at::Tensor leaving = window_.front();
      window_.pop_front();
      if (window_.empty()) {
        // window 1: the sequence was exactly the leaving observation.
        window_start_ = {end.conv.detach(), end.ssm.detach()};
      } else {
        torch::NoGradGuard no_grad;
        MambaState next = start;
        mamba_->Forward(leaving.unsqueeze(1), &next);
        window_start_ = next;
      }
    }
  } else {
    out = at::tanh(w_o_->forward(obs));
    last_gate_mean_ = 1.0;
  }
  previous_output_ = out.detach();
  ++steps_;
  return out;
}

std::map<std::string, at::Tensor> TemporalMemoryImpl::State() const {
  std::map<std::string, at::Tensor> state;
  state[kSteps] = at::full({1}, steps_, at::kLong);
  state[kLastGateMean] = at::full({1}, last_gate_mean_, at::kDouble);
  state[kPreviousOutput] = ToCpu(previous_output_);
  if (options_.use_mamba) {
    state[kWindowObservations] =
        window_.empty()
            ? at::empty({0, options_.dim}, at::TensorOptions().dtype(previous_output_.scalar_type()))
            : ToCpu(at::cat(std::vector<at::Tensor>(window_.begin(), window_.end()), 0));
    state[kWindowStartConv] = ToCpu(window_start_.conv);
    state[kWindowStartSsm] = ToCpu(window_start_.ssm);
  }
  return state;
}

void TemporalMemoryImpl::LoadState(const std::map<std::string, at::Tensor>& state) {
  std::set<std::string> expected = {kSteps, kLastGateMean, kPreviousOutput};
  if (options_.use_mamba) {
    expected.insert({kWindowObservations, kWindowStartConv, kWindowStartSsm});
  }
  for (const std::string& key : expected) {
    WSNERF_USER_CHECK(state.count(key) > 0, "temporal memory state lacks '", key, "'");
  }
  for (const auto& [key, tensor] : state) {
    WSNERF_USER_CHECK(expected.count(key) > 0, "temporal memory state has an unexpected key '",
                      key, "'", options_.use_mamba ? "" : " (use_mamba is false)");
  }

  const at::Tensor& steps = state.at(kSteps);
  WSNERF_USER_CHECK(steps.defined() && steps.numel() == 1 && steps.scalar_type() == at::kLong,
                    "temporal memory state 'steps' must be one int64");
  const int64_t steps_value = steps.item<int64_t>();
  WSNERF_USER_CHECK(steps_value >= 0, "temporal memory state 'steps' must be >= 0, got ",
                    steps_value);
  const at::Tensor& gate = state.at(kLastGateMean);
  WSNERF_USER_CHECK(gate.defined() && gate.numel() == 1 && gate.scalar_type() == at::kDouble,
                    "temporal memory state 'last_gate_mean' must be one float64");
  const double gate_value = gate.item<double>();
  WSNERF_USER_CHECK(gate_value >= 0.0 && gate_value <= 1.0,
                    "temporal memory state 'last_gate_mean' must be in [0, 1], got ", gate_value);
  const int64_t d = options_.dim;
  const at::Tensor& previous = GetFloat(state, kPreviousOutput, {1, d});

  std::deque<at::Tensor> window;
  MambaState start;
  if (options_.use_mamba) {
    const int64_t n = std::min<int64_t>(steps_value, options_.window - 1);
    const at::Tensor& observations = GetFloat(state, kWindowObservations, {n, d});
    const MambaOptions& m = options_.mamba;
    const at::Tensor& conv = GetFloat(state, kWindowStartConv, {1, m.DInner(), m.d_conv});
    const at::Tensor& ssm = GetFloat(state, kWindowStartSsm, {1, m.DInner(), m.d_state});
    for (int64_t i = 0; i < n; ++i) {
      window.push_back(observations.narrow(0, i, 1).to(ParamOptions()).clone());
    }
    start = {conv.to(ParamOptions()).clone(), ssm.to(ParamOptions()).clone()};
  }

  // All checks passed: commit.
  steps_ = steps_value;
  last_gate_mean_ = gate_value;
  previous_output_ = previous.to(ParamOptions()).clone();
  window_ = std::move(window);
  if (options_.use_mamba) window_start_ = start;
}

}  // namespace wsnerf
