#pragma once
// Volume-rendering compositing over packed samples (nerfacc volrend semantics):
//   tau_i = sigma_i * dt_i, alpha_i = 1 - exp(-tau_i), T_i = exp(-sum_{j<i} tau_j),
//   w_i = T_i alpha_i; rgb = sum w_i c_i, depth = sum w_i t_i, accumulation = sum w_i.
// The fused kernel (at::parallel_for over rays, per-ray double accumulation, no shared writes)
// has a fused backward returning gradients for sigma, rgb, t and dt:
//   dL/dtau_i = T_{i+1} (g . v_i) - sum_{j>i} w_j (g . v_j), v = (c, t, 1).
// CompositeReference is the plain-libtorch composition (segment cumsum) for parity tests.

#include <ATen/ATen.h>

namespace wsnerf {

struct CompositeOutput {
  at::Tensor rgb;           // [R,3]
  at::Tensor depth;         // [R]
  at::Tensor accumulation;  // [R]
  at::Tensor weights;       // [M] (w_i; not differentiable in the fused path)
};

// sigma [M], rgb [M,3], t [M], dt [M] (float or double), ray_offsets int64 [R+1] (samples of
// ray r are [ray_offsets[r], ray_offsets[r+1])). Differentiable w.r.t. sigma, rgb, t, dt.
CompositeOutput Composite(const at::Tensor& sigma, const at::Tensor& rgb, const at::Tensor& t,
                          const at::Tensor& dt, const at::Tensor& ray_offsets);

// Reference composition; also needs ray_indices int64 [M] (consistent with ray_offsets).
CompositeOutput CompositeReference(const at::Tensor& sigma, const at::Tensor& rgb,
                                   const at::Tensor& t, const at::Tensor& dt,
                                   const at::Tensor& ray_indices, const at::Tensor& ray_offsets);

}  // namespace wsnerf
