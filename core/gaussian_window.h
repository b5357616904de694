#pragma once
// The one Gaussian window of the project: SSIM (metrics/ssim.cc), NIQE's MSCN (metrics/niqe.cc),
// the differentiable SSIM of the guide loss (networks/ssim_loss.cc) and the experts' low-pass
// (ws_nerf/controller_parts.cc). Taps exp(-x^2 / (2 sigma^2)) at x = i - size/2, i = 0..size-1,
// summed in order and scaled by the reciprocal of the sum, in double (what MATLAB's fspecial and
// skimage compute; cv::getGaussianKernel rounds differently in the last bit, which would move
// every SSIM and NIQE value we report). 2-D windows are outer products of these.

#include <cmath>
#include <vector>

namespace wsnerf {

inline std::vector<double> GaussianWindow1d(int size, double sigma) {
  std::vector<double> taps(size > 0 ? size : 0);
  const int r = size / 2;
  double sum = 0.0;
  for (int i = 0; i < size; ++i) {
    const double x = i - r;
    taps[i] = std::exp(-(x * x) / (2.0 * sigma * sigma));
    sum += taps[i];
  }
  const double scale = 1.0 / sum;
  for (double& t : taps) t *= scale;
  return taps;
}

}  // namespace wsnerf
