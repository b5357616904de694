#pragma once
// SSIM in the conventions of SPEC section 4 / notes/metrics.md section 1, each exact:
//  - kDeblurNerf ("ssim_deblurnerf"): Deblur-NeRF/BAD-NeRF metrics.py: images mapped to [-1,1],
//    skimage<=0.19 structural_similarity(multichannel=True) defaults: 7x7 uniform window, sample
//    covariance (x49/48), data range 2, map cropped by 3 px, mean over channels.
//  - kGauss ("ssim_gauss"): 11x11 Gaussian (sigma 1.5), population covariance, data range 1,
//    valid region, mean over RGB (pytorch_msssim, dm_pix, nerfbaselines, torchmetrics < 1.5).
//  - kMatlab ("ssim_matlab"): Wang's ssim_index.m as in pyiqa's calibration: MATLAB rgb2gray of
//    the 8-bit image (rounded), L = 255, Gaussian 11 valid, no downsampling step.
// SsimParams exposes the building blocks so that other variants (DeepDeblurRF, torchmetrics >= 1.5,
// 3DGS pytorch-ssim) can be reproduced; the calibration test covers them too.

#include <ATen/ATen.h>

#include <string>
#include "core/enum_names.h"

namespace wsnerf {

enum class SsimConvention { kDeblurNerf, kGauss, kMatlab };
WSNERF_ENUM_NAMES(SsimConvention, {
    {SsimConvention::kDeblurNerf, "ssim_deblurnerf"}, {SsimConvention::kGauss, "ssim_gauss"},
    {SsimConvention::kMatlab, "ssim_matlab"}})

// "ssim_deblurnerf" | "ssim_gauss" | "ssim_matlab" and back; unknown names throw UserError.
std::string SsimConventionName(SsimConvention convention);
SsimConvention ParseSsimConvention(const std::string& name);

struct SsimParams {
  enum class Window { kUniform, kGaussian };
  // How the filtered maps are formed at the borders before averaging.
  enum class Border {
    kValid,        // only windows fully inside the image (skimage crop, MATLAB 'valid')
    kReflectSame,  // reflect-101 padding, whole map averaged (torchmetrics >= 1.5)
    kZeroSame,     // zero padding, whole map averaged (3DGS / pytorch-ssim)
  };
  enum class Color {
    kPerChannel,   // SSIM of each channel, then the mean over channels
    kMatlabGray,   // MATLAB rgb2gray of round(255 x), rounded; one channel
  };
  Window window = Window::kGaussian;
  int window_size = 11;                 // odd
  double sigma = 1.5;                   // Gaussian only
  bool sample_covariance = false;       // multiply variances by N/(N-1) (skimage default)
  double data_range = 1.0;              // L in C1 = (K1 L)^2, C2 = (K2 L)^2
  double k1 = 0.01;
  double k2 = 0.03;
  double value_scale = 1.0;             // x -> value_scale * x + value_offset before SSIM
  double value_offset = 0.0;
  bool round_values = false;            // round after scaling (pyiqa's x255 rounding)
  bool relu_cs = false;                 // clamp the contrast-structure map at 0 (pyiqa)
  Border border = Border::kValid;
  Color color = Color::kPerChannel;
  void Check() const;
};

// The parameters of a named convention.
SsimParams SsimParamsFor(SsimConvention convention);

// pred, gt: HxWxC float tensors of equal shape with values in [0,1]. Double-precision filtering
// (separable, OpenCV). Throws UserError for mismatched shapes or an image smaller than the window.
double Ssim(const at::Tensor& pred, const at::Tensor& gt, SsimConvention convention);
double Ssim(const at::Tensor& pred, const at::Tensor& gt, const SsimParams& params);

}  // namespace wsnerf
