#include "ws_nerf/damping.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/error.h"

namespace wsnerf {
namespace {

const at::Tensor& Require(const std::map<std::string, at::Tensor>& state, const std::string& key,
                          int64_t numel, at::ScalarType dtype) {
  const auto it = state.find(key);
  WSNERF_USER_CHECK(it != state.end(), "damping state: missing '", key, "'");
  WSNERF_USER_CHECK(it->second.dim() == 1 && it->second.numel() == numel &&
                        it->second.scalar_type() == dtype,
                    "damping state: '", key, "' must be [", numel, "] ", dtype, ", got ",
                    it->second.sizes(), " ", it->second.scalar_type());
  return it->second;
}

at::Tensor Long(int64_t v) { return at::full({1}, v, at::TensorOptions().dtype(at::kLong)); }
at::Tensor Real(double v) { return at::full({1}, v, at::TensorOptions().dtype(at::kDouble)); }

int64_t LongOf(const std::map<std::string, at::Tensor>& state, const std::string& key) {
  return Require(state, key, 1, at::kLong).item<int64_t>();
}
double RealOf(const std::map<std::string, at::Tensor>& state, const std::string& key) {
  return Require(state, key, 1, at::kDouble).item<double>();
}

}  // namespace

void DampingOptions::Check() const {
  WSNERF_USER_CHECK(beta >= 0 && beta < 1, "damping.beta must be in [0, 1), got ", beta);
  WSNERF_USER_CHECK(std::isfinite(epsilon), "damping.epsilon must be finite");
  WSNERF_USER_CHECK(variance_window >= 1 && variance_window <= 100000,
                    "damping.variance_window must be in [1, 100000], got ", variance_window);
  WSNERF_USER_CHECK(delta >= 0, "damping.delta must be non-negative (inf disables the variance "
                    "trigger), got ", delta);
  WSNERF_USER_CHECK(warmup_fraction >= 0 && warmup_fraction <= 1,
                    "damping.warmup_fraction must be in [0, 1], got ", warmup_fraction);
  WSNERF_USER_CHECK(std::isfinite(decay_rate) && decay_rate >= 0,
                    "damping.decay_rate must be non-negative, got ", decay_rate);
  WSNERF_USER_CHECK(std::isfinite(recovery_rate) && recovery_rate >= 0,
                    "damping.recovery_rate must be non-negative, got ", recovery_rate);
  WSNERF_USER_CHECK(std::isfinite(routing_rate) && routing_rate >= 0,
                    "damping.routing_rate must be non-negative, got ", routing_rate);
  WSNERF_USER_CHECK(conservative_index >= 0, "damping.conservative_index must be >= 0, got ",
                    conservative_index);
}

Damping::Damping(const DampingOptions& options) : options_(options) { options_.Check(); }

bool Damping::Update(double reward, int64_t step, int64_t total_steps) {
  WSNERF_USER_CHECK(std::isfinite(reward), "damping: non-finite reward ", reward,
                    " at step ", step);
  WSNERF_CHECK(total_steps > 0 && step >= 0, "damping: step ", step, " of ", total_steps);
  const bool warm = static_cast<double>(step) >=
                    options_.warmup_fraction * static_cast<double>(total_steps);
  // Warm-up rewards stay out of Rbar and the window (header): the first one measures the field
  // coming into existence (+13 NIQE points on the quick scenes, against |R| < 0.1 late in
  // training), and an EMA seeded with it stays positive for the rest of a run.
  if (!warm) {
    damped_ = false;
    return false;
  }
  rbar_ = count_ == 0 ? reward : options_.beta * rbar_ + (1.0 - options_.beta) * reward;
  ++count_;
  window_.push_back(reward);
  while (static_cast<int64_t>(window_.size()) > options_.variance_window) window_.pop_front();
  double mean = 0.0;
  for (double r : window_) mean += r;
  mean /= static_cast<double>(window_.size());
  double sq = 0.0;
  for (double r : window_) sq += (r - mean) * (r - mean);
  variance_ = sq / static_cast<double>(window_.size());

  const bool trigger = (rbar_ < options_.epsilon || variance_ > options_.delta);
  if (trigger && !damped_) {
    t0_ = count_;
    t0_step_ = step;
    c_t0_ = std::numeric_limits<double>::quiet_NaN();
  } else if (!trigger && damped_) {
    t1_ = count_;
    // No Confidence() call during the episode: nothing decayed, nothing to resume from.
    recovering_ = !std::isnan(c_t0_);
    if (recovering_) {
      c_end_ = c_t0_ * std::exp(-options_.decay_rate * static_cast<double>(t1_ - t0_));
    }
  }
  damped_ = trigger;
  return damped_;
}

double Damping::Confidence(double c_raw) {
  WSNERF_CHECK(std::isfinite(c_raw), "damping: non-finite confidence ", c_raw);
  const auto ramp = [&] {
    return c_end_ * std::exp(options_.recovery_rate * static_cast<double>(count_ - t1_));
  };
  if (damped_) {
    if (std::isnan(c_t0_)) {
      // A new episode begun while the resume ramp still capped C starts from the capped value.
      c_t0_ = recovering_ ? std::min(c_raw, ramp()) : c_raw;
      recovering_ = false;
    }
    return c_t0_ * std::exp(-options_.decay_rate * static_cast<double>(count_ - t0_));
  }
  if (recovering_) {
    const double cap = ramp();
    if (c_raw <= cap) {
      recovering_ = false;  // hand-over: the ramp has met the controller's value
      return c_raw;
    }
    return cap;
  }
  return c_raw;
}

at::Tensor Damping::Routing(const at::Tensor& w_raw) const {
  WSNERF_CHECK(w_raw.dim() >= 1 && w_raw.size(-1) > options_.conservative_index,
               "damping: routing weights ", w_raw.sizes(), " have no expert ",
               options_.conservative_index);
  if (!damped_) return w_raw.clone();
  const double a = 1.0 - std::exp(-options_.routing_rate * static_cast<double>(count_ - t0_));
  at::Tensor target = at::zeros_like(w_raw);
  target.select(-1, options_.conservative_index).fill_(1.0);
  return (1.0 - a) * w_raw + a * target;
}

std::map<std::string, at::Tensor> Damping::State() const {
  std::vector<double> window(options_.variance_window, 0.0);
  std::copy(window_.begin(), window_.end(), window.begin());
  return {
      {"count", Long(count_)},
      {"rbar", Real(rbar_)},
      {"variance", Real(variance_)},
      {"window", at::tensor(window, at::TensorOptions().dtype(at::kDouble))},
      {"window_size", Long(static_cast<int64_t>(window_.size()))},
      {"damped", Long(damped_ ? 1 : 0)},
      {"t0", Long(t0_)},
      {"t0_step", Long(t0_step_)},
      {"c_t0", Real(c_t0_)},
      {"recovering", Long(recovering_ ? 1 : 0)},
      {"t1", Long(t1_)},
      {"c_end", Real(c_end_)},
  };
}

void Damping::LoadState(const std::map<std::string, at::Tensor>& state) {
  const at::Tensor window =
      Require(state, "window", options_.variance_window, at::kDouble).contiguous();
  const int64_t window_size = LongOf(state, "window_size");
  WSNERF_USER_CHECK(window_size >= 0 && window_size <= options_.variance_window,
                    "damping state: window_size ", window_size, " outside [0, ",
                    options_.variance_window, "]");
  Damping loaded(options_);
  loaded.count_ = LongOf(state, "count");
  loaded.rbar_ = RealOf(state, "rbar");
  loaded.variance_ = RealOf(state, "variance");
  const double* w = window.data_ptr<double>();
  loaded.window_.assign(w, w + window_size);
  loaded.damped_ = LongOf(state, "damped") != 0;
  loaded.t0_ = LongOf(state, "t0");
  loaded.t0_step_ = LongOf(state, "t0_step");
  loaded.c_t0_ = RealOf(state, "c_t0");
  loaded.recovering_ = LongOf(state, "recovering") != 0;
  loaded.t1_ = LongOf(state, "t1");
  loaded.c_end_ = RealOf(state, "c_end");
  *this = loaded;
}

}  // namespace wsnerf
