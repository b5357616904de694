#pragma once
// PSNR in the two conventions the deblurring papers use (notes/metrics.md section 1.3).
// Inputs are HxWxC float tensors (an Image's data) of equal shape, values on [0, data_range].
// Computed in double precision.

#include <ATen/ATen.h>

namespace wsnerf {

// `psnr`: 10 log10(R^2 / MSE), MSE pooled over all pixels and channels (skimage,
// torchmetrics, Deblur-NeRF/BAD-NeRF). Identical images give +inf.
double Psnr(const at::Tensor& pred, const at::Tensor& gt, double data_range = 1.0);

// `psnr_chmean`: the mean over channels of per-channel PSNRs (3DGS utils/image_utils.psnr as used
// by DeepDeblurRF).
double PsnrChannelMean(const at::Tensor& pred, const at::Tensor& gt, double data_range = 1.0);

// Throws UserError unless both are defined float HxWxC tensors of equal shape.
void CheckSameImageShape(const at::Tensor& pred, const at::Tensor& gt, const char* metric);

}  // namespace wsnerf
