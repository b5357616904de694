#pragma once
// The proxy render input of Ng (networks/deblur_training.h): a degraded copy of the sharp GT
// standing in for a radiance-field render.

#include <ATen/ATen.h>

#include <cstdint>

namespace wsnerf {

// How the proxy render input of Ng is made from the sharp GT crop. The ranges are wide enough
// to cover the renders of a field early in training, not only a converged one: Ng is asked to
// refine D from those at the first DeepDeblurRF cycle boundaries. Measured on the quick motion
// scene (seed 0, deepdeblurrf, 4 refreshes): with blur <= 1.2, shift <= 0.75, warp <= 0.5,
// noise <= 0.02 the refreshes lowered test PSNR/SSIM to 19.10 / 0.389 (no refresh: 19.59 /
// 0.445, nerf 19.49 / 0.428); with the ranges below 19.56 / 0.462 (Ng validation: 20.50 dB fed a
// proxy, 18.81 fed the blurry image, against 22.46 and 18.31 with the narrow ranges).
struct ProxyRenderOptions {
  // Gaussian blur sigma ~ U(0, blur_sigma_max) pixels (NeRF renders are softer than the GT).
  double blur_sigma_max = 2.5;
  // Global shift ~ U(-shift_max, shift_max) pixels per axis (pose error).
  double shift_max = 1.5;
  // Smooth warp: displacements ~ U(-warp_max, warp_max) pixels on a 4x4 grid spanning the
  // crop, bilinearly upsampled (local geometry error).
  double warp_max = 1.0;
  // Per-channel gain ~ U(1 - gain_max, 1 + gain_max) (appearance drift).
  double gain_max = 0.03;
  // Gaussian noise std ~ U(0, noise_std_max) (sampling noise of renders).
  double noise_std_max = 0.05;
  void Check() const;
};

// The proxy render of sharp NCHW crops (values in [0,1]) with parameters drawn from `seed`
// (exposed for tests and for evaluating Ng on held-out views).
at::Tensor ProxyRender(const at::Tensor& sharp_nchw, const ProxyRenderOptions& options,
                       uint64_t seed);

}  // namespace wsnerf
