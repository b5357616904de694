#include "engine/field/sample_pruning.h"

#include "core/error.h"

#include <ATen/Parallel.h>

#include <cmath>

namespace wsnerf {
namespace {

void CheckInputs(const at::Tensor& sigma, const at::Tensor& dt, const at::Tensor& ray_offsets) {
  WSNERF_CHECK(sigma.dim() == 1 && sigma.scalar_type() == at::kFloat, "sigma must be float32 [M]");
  WSNERF_CHECK(dt.sizes() == sigma.sizes() && dt.scalar_type() == at::kFloat,
               "dt must be float32 [M]");
  WSNERF_CHECK(ray_offsets.dim() == 1 && ray_offsets.size(0) >= 1 &&
                   ray_offsets.scalar_type() == at::kLong,
               "ray_offsets must be int64 [R+1]");
}

}  // namespace

void PruneOptions::Check() const {
  WSNERF_USER_CHECK(std::isfinite(early_stop_eps) && early_stop_eps >= 0 && early_stop_eps < 1,
                    "render.early_stop_eps must be in [0, 1), got ", early_stop_eps);
  WSNERF_USER_CHECK(std::isfinite(alpha_threshold) && alpha_threshold >= 0 &&
                        alpha_threshold < 1,
                    "render.alpha_threshold must be in [0, 1), got ", alpha_threshold);
  WSNERF_USER_CHECK(check_every >= 1, "render.prune_check_every must be >= 1, got ", check_every);
  WSNERF_USER_CHECK(std::isfinite(min_saving) && min_saving >= 0 && min_saving <= 1,
                    "render.prune_min_saving must be in [0, 1], got ", min_saving);
}

bool PruneSchedule::ShouldPrune(int64_t step) const {
  if (!options_.Enabled()) return false;
  return active_ || step % options_.check_every == 0;
}

PruneOptions PruneSchedule::OptionsAt(int64_t step) const {
  if (ShouldPrune(step)) return options_;
  PruneOptions off = options_;
  off.early_stop_eps = 0;
  off.alpha_threshold = 0;
  return off;
}

void PruneSchedule::Record(int64_t step, int64_t marched, int64_t kept) {
  if (step % options_.check_every != 0 || marched <= 0) return;
  active_ = double(marched - kept) >= options_.min_saving * double(marched);
}

at::Tensor ContributingSamples(const at::Tensor& sigma_in, const at::Tensor& dt_in,
                               const at::Tensor& offsets_in, const PruneOptions& options) {
  options.Check();
  CheckInputs(sigma_in, dt_in, offsets_in);
  if (!sigma_in.device().is_cpu()) {
    // Non-CPU devices: the generic-ATen reference needs the per-sample ray index.
    const at::Tensor counts = offsets_in.slice(0, 1) - offsets_in.slice(0, 0, -1);
    const at::Tensor ray_indices = at::repeat_interleave(
        at::arange(counts.size(0), counts.options()), counts, sigma_in.size(0));
    return ContributingSamplesReference(sigma_in, dt_in, ray_indices, offsets_in, options);
  }
  const at::Tensor sigma = sigma_in.detach().contiguous();
  const at::Tensor dt = dt_in.detach().contiguous();
  const at::Tensor offsets = offsets_in.contiguous();
  const float* s = sigma.data_ptr<float>();
  const float* d = dt.data_ptr<float>();
  const int64_t* off = offsets.data_ptr<int64_t>();
  at::Tensor keep = at::empty({sigma.size(0)}, at::kBool);
  bool* k = keep.data_ptr<bool>();
  const double eps = options.early_stop_eps;
  const double alpha_min = options.alpha_threshold;
  at::parallel_for(0, offsets.size(0) - 1, 256, [&](int64_t begin, int64_t end) {
    for (int64_t r = begin; r < end; ++r) {
      double transmittance = 1.0;
      for (int64_t i = off[r]; i < off[r + 1]; ++i) {
        const double alpha = 1.0 - std::exp(-double(s[i]) * double(d[i]));
        k[i] = transmittance >= eps && alpha >= alpha_min;
        transmittance *= 1.0 - alpha;
      }
    }
  });
  return keep;
}

at::Tensor ContributingSamplesReference(const at::Tensor& sigma, const at::Tensor& dt,
                                        const at::Tensor& ray_indices,
                                        const at::Tensor& ray_offsets,
                                        const PruneOptions& options) {
  options.Check();
  CheckInputs(sigma, dt, ray_offsets);
  const at::Tensor tau = (sigma.detach().to(at::kDouble) * dt.detach().to(at::kDouble));
  // Exclusive cumulative sum within each ray: global inclusive cumsum minus the ray's start.
  const at::Tensor inclusive = at::cumsum(tau, 0);
  const at::Tensor before = inclusive - tau;
  const at::Tensor starts = ray_offsets.slice(0, 0, -1).index_select(0, ray_indices);
  const at::Tensor base =
      at::cat({at::zeros({1}, tau.options()), inclusive}).index_select(0, starts);
  const at::Tensor transmittance = at::exp(-(before - base));
  const at::Tensor alpha = 1 - at::exp(-tau);
  return (transmittance >= options.early_stop_eps) & (alpha >= options.alpha_threshold);
}

PackedSamples SelectSamples(const PackedSamples& samples, const at::Tensor& keep) {
  WSNERF_CHECK(keep.dim() == 1 && keep.size(0) == samples.NumSamples() &&
                   keep.scalar_type() == at::kBool,
               "keep must be bool [M]");
  const int64_t num_rays = samples.ray_offsets.size(0) - 1;
  const at::Tensor index = at::nonzero(keep).squeeze(1);
  PackedSamples out;
  out.ray_indices = samples.ray_indices.index_select(0, index);
  out.t = samples.t.index_select(0, index);
  out.dt = samples.dt.index_select(0, index);
  const at::Tensor counts = at::bincount(out.ray_indices, {}, num_rays);
  out.ray_offsets = at::cat({at::zeros({1}, counts.options()), at::cumsum(counts, 0)});
  return out;
}

}  // namespace wsnerf
