#include "metrics/psnr.h"

#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/psnr.h"

namespace wsnerf {

void CheckSameImageShape(const at::Tensor& pred, const at::Tensor& gt, const char* metric) {
  WSNERF_USER_CHECK(pred.defined() && gt.defined(), metric, ": undefined image");
  WSNERF_USER_CHECK(pred.dim() == 3 && gt.dim() == 3, metric, ": images must be HxWxC, got ",
                    pred.sizes(), " and ", gt.sizes());
  WSNERF_USER_CHECK(pred.sizes() == gt.sizes(), metric, ": image sizes differ: ", pred.sizes(),
                    " vs ", gt.sizes());
  WSNERF_USER_CHECK(pred.numel() > 0, metric, ": empty image");
  WSNERF_USER_CHECK(at::isFloatingType(pred.scalar_type()) && at::isFloatingType(gt.scalar_type()),
                    metric, ": images must be floating point");
}

namespace {

// Per-channel sums of squared differences in double.
std::vector<double> ChannelSquaredErrors(const at::Tensor& pred, const at::Tensor& gt) {
  at::Tensor a = pred.to(at::kCPU, at::kDouble).contiguous();
  at::Tensor b = gt.to(at::kCPU, at::kDouble).contiguous();
  const int64_t channels = a.size(2);
  const int64_t pixels = a.size(0) * a.size(1);
  const double* pa = a.data_ptr<double>();
  const double* pb = b.data_ptr<double>();
  std::vector<double> sse(channels, 0.0);
  for (int64_t i = 0; i < pixels; ++i) {
    for (int64_t c = 0; c < channels; ++c) {
      const double d = pa[i * channels + c] - pb[i * channels + c];
      sse[c] += d * d;
    }
  }
  return sse;
}

}  // namespace

double Psnr(const at::Tensor& pred, const at::Tensor& gt, double data_range) {
  CheckSameImageShape(pred, gt, "psnr");
  WSNERF_USER_CHECK(data_range > 0, "psnr: data_range must be positive");
  const std::vector<double> sse = ChannelSquaredErrors(pred, gt);
  double total = 0.0;
  for (double s : sse) total += s;
  const double mse = total / static_cast<double>(pred.numel());
  WSNERF_USER_CHECK(std::isfinite(mse), "psnr: non-finite pixel values");
  return PsnrFromMse(mse, data_range);
}

double PsnrChannelMean(const at::Tensor& pred, const at::Tensor& gt, double data_range) {
  CheckSameImageShape(pred, gt, "psnr_chmean");
  WSNERF_USER_CHECK(data_range > 0, "psnr_chmean: data_range must be positive");
  const std::vector<double> sse = ChannelSquaredErrors(pred, gt);
  const double pixels = static_cast<double>(pred.size(0) * pred.size(1));
  double sum = 0.0;
  for (double s : sse) {
    WSNERF_USER_CHECK(std::isfinite(s), "psnr_chmean: non-finite pixel values");
    sum += PsnrFromMse(s / pixels, data_range);
  }
  return sum / static_cast<double>(sse.size());
}

}  // namespace wsnerf
