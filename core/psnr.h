#pragma once
// The one PSNR formula of the project: metrics/psnr.cc (the reported metric, which validates its
// inputs) and the trainer's probe (which must not throw on a diverging render, so a NaN MSE gives
// a NaN PSNR) both end here.

#include <cmath>
#include <limits>

namespace wsnerf {

// 10 log10(R^2 / MSE); +inf for MSE 0, NaN for a NaN MSE.
inline double PsnrFromMse(double mse, double data_range = 1.0) {
  if (mse == 0.0) return std::numeric_limits<double>::infinity();
  return 10.0 * std::log10(data_range * data_range / mse);
}

}  // namespace wsnerf
