#include "networks/ssim_loss.h"

#include <cmath>

#include "core/error.h"
#include "core/gaussian_window.h"

namespace wsnerf {

void SsimLossOptions::Check() const {
  WSNERF_USER_CHECK(window_size >= 1 && window_size % 2 == 1,
                    "ssim_loss.window_size must be odd and positive, got ", window_size);
  WSNERF_USER_CHECK(std::isfinite(sigma) && sigma > 0, "ssim_loss.sigma must be positive, got ",
                    sigma);
  WSNERF_USER_CHECK(std::isfinite(k1) && std::isfinite(k2) && k1 >= 0 && k2 >= 0,
                    "ssim_loss.k1 and k2 must be non-negative, got ", k1, ", ", k2);
  WSNERF_USER_CHECK(std::isfinite(data_range) && data_range > 0,
                    "ssim_loss.data_range must be positive, got ", data_range);
}

void GuideLossOptions::Check() const {
  WSNERF_USER_CHECK(ssim_weight >= 0 && ssim_weight <= 1,
                    "guide_loss.ssim_weight must be in [0, 1], got ", ssim_weight);
  ssim.Check();
}

namespace {

// Normalised 1-D Gaussian of `size` taps (the weights of metrics/ssim.cc).
at::Tensor GaussianWindow(int size, double sigma, const at::TensorOptions& options) {
  return at::tensor(GaussianWindow1d(size, sigma), at::kDouble).to(options);
}

}  // namespace

at::Tensor SsimPatches(const at::Tensor& a, const at::Tensor& b, const SsimLossOptions& options) {
  options.Check();
  WSNERF_CHECK(a.dim() == 4, "SsimPatches: expected [P,h,w,C] patches, got ", a.sizes());
  WSNERF_CHECK(a.sizes() == b.sizes(), "SsimPatches: shapes differ: ", a.sizes(), " vs ",
               b.sizes());
  const int64_t p = a.size(0), h = a.size(1), w = a.size(2), c = a.size(3);
  const int ws = options.window_size;
  WSNERF_USER_CHECK(h >= ws && w >= ws, "SSIM loss: patch ", h, "x", w, " is smaller than the ",
                    ws, "x", ws, " window (ssim_loss.window_size)");
  WSNERF_CHECK(p > 0 && c > 0, "SsimPatches: empty input ", a.sizes());
  // Every (patch, channel) becomes one single-channel image, so a valid convolution can never
  // reach across a patch border; the five local moments share one batched pass.
  const at::Tensor x = a.permute({0, 3, 1, 2}).reshape({p * c, 1, h, w});
  const at::Tensor y = b.permute({0, 3, 1, 2}).reshape({p * c, 1, h, w});
  const at::Tensor g = GaussianWindow(ws, options.sigma, a.options());
  at::Tensor m = at::cat({x, y, x * x, y * y, x * y}, 0);
  m = at::conv2d(m, g.view({1, 1, ws, 1}));
  m = at::conv2d(m, g.view({1, 1, 1, ws}));
  const std::vector<at::Tensor> mom = m.chunk(5, 0);
  const at::Tensor& mx = mom[0];
  const at::Tensor& my = mom[1];
  const at::Tensor mxx = mx * mx, myy = my * my, mxy = mx * my;
  const at::Tensor vx = mom[2] - mxx;
  const at::Tensor vy = mom[3] - myy;
  const at::Tensor vxy = mom[4] - mxy;
  const double c1 = std::pow(options.k1 * options.data_range, 2);
  const double c2 = std::pow(options.k2 * options.data_range, 2);
  const at::Tensor ssim_map =
      ((2.0 * mxy + c1) * (2.0 * vxy + c2)) / ((mxx + myy + c1) * (vx + vy + c2));
  // Every (patch, channel) has the same number of windows: the plain mean is the mean over
  // patches and channels of their mean SSIM.
  return ssim_map.mean();
}

at::Tensor GuideLoss(const at::Tensor& a, const at::Tensor& b, const GuideLossOptions& options) {
  options.Check();
  const at::Tensor l1 = (a - b).abs().mean();
  const at::Tensor dssim = 1.0 - SsimPatches(a, b, options.ssim);
  return (1.0 - options.ssim_weight) * l1 + options.ssim_weight * dssim;
}

at::Tensor GuideLossWithScatter(const at::Tensor& a, const at::Tensor& b,
                                const at::Tensor& a_scatter, const at::Tensor& b_scatter,
                                const GuideLossOptions& options) {
  options.Check();
  const at::Tensor l1 = at::cat({(a - b).abs().reshape({-1}),
                                 (a_scatter - b_scatter).abs().reshape({-1})})
                            .mean();
  const at::Tensor dssim = 1.0 - SsimPatches(a, b, options.ssim);
  return (1.0 - options.ssim_weight) * l1 + options.ssim_weight * dssim;
}

}  // namespace wsnerf
