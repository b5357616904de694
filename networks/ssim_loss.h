#pragma once
// Differentiable SSIM and the guide loss of WS-NeRF (SPEC 6 "Loss": L_guide = 0.8 L1 + 0.2 (1 -
// SSIM) between the sharp rendered patch and I_guide). It works on the trainer's patch batches
// ([P,s,s,3], PatchRenders in engine/trainer/trainer_hooks.h) with autograd, so it is written with
// libtorch ops only; metrics/ssim.h is the evaluation SSIM (OpenCV, double, no gradient).
//
// The convention is metrics/ssim.h's "ssim_gauss" (pytorch_msssim, the SSIM of DeepDeblurRF's
// 0.8 L1 + 0.2 (1 - SSIM) loss, notes/deepdeblurrf.md): separable Gaussian window, population
// covariance, C1 = (K1 L)^2, C2 = (K2 L)^2, and only windows that lie wholly inside one patch,
// so no window ever mixes pixels of two patches (patches are not neighbours in the image).

#include <ATen/ATen.h>

namespace wsnerf {

struct SsimLossOptions {
  // Side of the Gaussian window (odd). 11 (with sigma 1.5) is the ssim_gauss convention and
  // DeepDeblurRF's guide loss; a 16x16 patch (tiny and quick presets) still holds 6x6 = 36 valid
  // windows per channel, and the window's weights at its rim (exp(-25/4.5) = 0.4% of the centre)
  // show the truncation is harmless, where a 7x7 window would cut the Gaussian at 13%.
  int window_size = 11;
  // Standard deviation of the Gaussian window in pixels.
  double sigma = 1.5;
  // Stabilising constants C1 = (k1 data_range)^2, C2 = (k2 data_range)^2 (Wang et al. 2004).
  double k1 = 0.01;
  double k2 = 0.03;
  // Dynamic range of the values: 1 for sRGB in [0,1].
  double data_range = 1.0;

  void Check() const;
};

// Mean SSIM of a and b, [P,h,w,C] (the trainer's [P,s,s,3] sRGB patches in [0,1]) of equal
// shape, over patches, channels and the valid windows of each patch; h, w >= window_size.
// Returns a scalar in the inputs' dtype that carries gradients to both inputs.
at::Tensor SsimPatches(const at::Tensor& a, const at::Tensor& b,
                       const SsimLossOptions& options = {});

struct GuideLossOptions {
  // Weight of (1 - SSIM); the L1 term gets 1 - ssim_weight (SPEC 6 and DeepDeblurRF: 0.2).
  double ssim_weight = 0.2;
  SsimLossOptions ssim;

  void Check() const;
};

// L_guide = (1 - w) mean|a - b| + w (1 - SsimPatches(a, b)), w = ssim_weight (0.8 L1 +
// 0.2 (1 - SSIM) by default). a: the sharp rendered patches, b: I_guide (pass it detached: no
// gradient of the radiance-field loss may reach the controller).
at::Tensor GuideLoss(const at::Tensor& a, const at::Tensor& b, const GuideLossOptions& options = {});
// The same with a step's scatter patches (sampler.scatter_patches) as well: the L1 term is the mean
// over the pixels of both groups, SSIM only over the patches (a scatter patch is too small for a
// window). a_scatter / b_scatter: [Q,t,t,3].
at::Tensor GuideLossWithScatter(const at::Tensor& a, const at::Tensor& b,
                                const at::Tensor& a_scatter, const at::Tensor& b_scatter,
                                const GuideLossOptions& options = {});

}  // namespace wsnerf
