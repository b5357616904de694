#include "metrics/ssim.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <vector>

#include "core/error.h"
#include "core/gaussian_window.h"
#include "metrics/psnr.h"

namespace wsnerf {

std::string SsimConventionName(SsimConvention convention) {
  return EnumName(convention);
}

SsimConvention ParseSsimConvention(const std::string& name) {
  return ParseEnum<SsimConvention>(name, "SSIM convention");
}

void SsimParams::Check() const {
  WSNERF_USER_CHECK(window_size >= 1 && window_size % 2 == 1,
                    "ssim: window_size must be odd and positive, got ", window_size);
  WSNERF_USER_CHECK(window != Window::kGaussian || sigma > 0, "ssim: sigma must be positive");
  WSNERF_USER_CHECK(data_range > 0, "ssim: data_range must be positive");
  WSNERF_USER_CHECK(k1 >= 0 && k2 >= 0, "ssim: K1 and K2 must be non-negative");
  WSNERF_USER_CHECK(!sample_covariance || window_size > 1,
                    "ssim: sample covariance needs a window larger than 1");
}

SsimParams SsimParamsFor(SsimConvention convention) {
  SsimParams p;
  switch (convention) {
    case SsimConvention::kDeblurNerf:
      // im*2-1 then skimage defaults: uniform 7, sample covariance, dtype range 2 (float, <=0.19).
      p.window = SsimParams::Window::kUniform;
      p.window_size = 7;
      p.sample_covariance = true;
      p.data_range = 2.0;
      p.value_scale = 2.0;
      p.value_offset = -1.0;
      break;
    case SsimConvention::kGauss:
      break;  // the defaults: Gaussian 11/1.5, population, range 1, valid, per channel
    case SsimConvention::kMatlab:
      p.color = SsimParams::Color::kMatlabGray;
      p.data_range = 255.0;
      break;
  }
  return p;
}

namespace {

// MATLAB rgb2gray coefficients (the exact values its code uses, notes/metrics.md 1.4).
constexpr double kGrayR = 0.298936021293776;
constexpr double kGrayG = 0.587043074451121;
constexpr double kGrayB = 0.114020904255103;

// Rounds half away from zero, as MATLAB's round and its uint8 conversions.
inline double MatlabRound(double v) { return std::round(v); }

// The image SSIM works on: HxW with C channels (CV_64FC(C)) after the value transform, or the
// MATLAB gray image (one channel, 0..255).
cv::Mat ToSsimImage(const at::Tensor& hwc, const SsimParams& p) {
  at::Tensor t = hwc.to(at::kCPU, at::kDouble).contiguous();
  const int h = static_cast<int>(t.size(0));
  const int w = static_cast<int>(t.size(1));
  const int c = static_cast<int>(t.size(2));
  const double* src = t.data_ptr<double>();
  if (p.color == SsimParams::Color::kMatlabGray) {
    WSNERF_USER_CHECK(c == 3 || c == 1, "ssim_matlab: needs 1 or 3 channels, got ", c);
    cv::Mat gray(h, w, CV_64F);
    for (int y = 0; y < h; ++y) {
      double* row = gray.ptr<double>(y);
      for (int x = 0; x < w; ++x) {
        const double* px = src + (static_cast<int64_t>(y) * w + x) * c;
        if (c == 1) {
          row[x] = MatlabRound(255.0 * px[0]);
        } else {
          const double r = MatlabRound(255.0 * px[0]);
          const double g = MatlabRound(255.0 * px[1]);
          const double b = MatlabRound(255.0 * px[2]);
          row[x] = MatlabRound(kGrayR * r + kGrayG * g + kGrayB * b);
        }
      }
    }
    return gray;
  }
  WSNERF_USER_CHECK(c >= 1 && c <= 4, "ssim: needs 1 to 4 channels, got ", c);
  const cv::Mat view(h, w, CV_64FC(c), const_cast<double*>(src));
  cv::Mat out;
  view.convertTo(out, CV_64F, p.value_scale, p.value_offset);
  if (p.round_values) {
    double* d = out.ptr<double>();
    for (size_t i = 0; i < out.total() * c; ++i) d[i] = std::round(d[i]);
  }
  return out;
}

cv::Mat Kernel1d(const SsimParams& p) {
  if (p.window == SsimParams::Window::kUniform) {
    return cv::Mat(p.window_size, 1, CV_64F, cv::Scalar(1.0 / p.window_size));
  }
  return cv::Mat(GaussianWindow1d(p.window_size, p.sigma), /*copyData=*/true);
}

// Mean SSIM of each channel of x and y (CV_64FC(C)).
std::vector<double> ChannelSsims(const cv::Mat& x, const cv::Mat& y, const SsimParams& p) {
  int border = cv::BORDER_REFLECT;  // irrelevant for the valid region, which is cropped below
  if (p.border == SsimParams::Border::kReflectSame) border = cv::BORDER_REFLECT_101;
  if (p.border == SsimParams::Border::kZeroSame) border = cv::BORDER_CONSTANT;
  const cv::Mat kernel = Kernel1d(p);
  // The five local moments, filtered in parallel (each is one separable pass over C channels).
  const cv::Mat inputs[5] = {x, y, x.mul(x), y.mul(y), x.mul(y)};
  cv::Mat m[5];
  cv::parallel_for_(cv::Range(0, 5), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      if (p.window == SsimParams::Window::kUniform) {
        cv::boxFilter(inputs[i], m[i], CV_64F, cv::Size(p.window_size, p.window_size),
                      cv::Point(-1, -1), true, border);
      } else {
        cv::sepFilter2D(inputs[i], m[i], CV_64F, kernel, kernel, cv::Point(-1, -1), 0.0, border);
      }
    }
  });
  const int cn = x.channels();
  const double np = static_cast<double>(p.window_size) * p.window_size;
  const double cov_norm = p.sample_covariance ? np / (np - 1.0) : 1.0;
  const double c1 = (p.k1 * p.data_range) * (p.k1 * p.data_range);
  const double c2 = (p.k2 * p.data_range) * (p.k2 * p.data_range);
  const int r = p.border == SsimParams::Border::kValid ? p.window_size / 2 : 0;
  std::vector<double> sums(cn, 0.0);
  for (int row = r; row < x.rows - r; ++row) {
    const double* pux = m[0].ptr<double>(row);
    const double* puy = m[1].ptr<double>(row);
    const double* puxx = m[2].ptr<double>(row);
    const double* puyy = m[3].ptr<double>(row);
    const double* puxy = m[4].ptr<double>(row);
    for (int col = r; col < x.cols - r; ++col) {
      for (int k = 0; k < cn; ++k) {
        const int i = col * cn + k;
        const double mx = pux[i], my = puy[i];
        const double vx = cov_norm * (puxx[i] - mx * mx);
        const double vy = cov_norm * (puyy[i] - my * my);
        const double vxy = cov_norm * (puxy[i] - mx * my);
        const double luminance = (2.0 * mx * my + c1) / (mx * mx + my * my + c1);
        double cs = (2.0 * vxy + c2) / (vx + vy + c2);
        if (p.relu_cs && cs < 0.0) cs = 0.0;
        sums[k] += luminance * cs;
      }
    }
  }
  const double count = static_cast<double>(x.rows - 2 * r) * static_cast<double>(x.cols - 2 * r);
  for (double& v : sums) v /= count;
  return sums;
}

}  // namespace

double Ssim(const at::Tensor& pred, const at::Tensor& gt, const SsimParams& params) {
  params.Check();
  CheckSameImageShape(pred, gt, "ssim");
  WSNERF_USER_CHECK(pred.size(0) >= params.window_size && pred.size(1) >= params.window_size,
                    "ssim: image ", pred.size(0), "x", pred.size(1),
                    " is smaller than the ", params.window_size, "x", params.window_size,
                    " window");
  const std::vector<double> per_channel =
      ChannelSsims(ToSsimImage(pred, params), ToSsimImage(gt, params), params);
  double sum = 0.0;
  for (double v : per_channel) sum += v;
  const double mean = sum / static_cast<double>(per_channel.size());
  // NaN/Inf pixels propagate into the mean; checking the result costs nothing.
  WSNERF_USER_CHECK(std::isfinite(mean), "ssim: non-finite pixel values");
  return mean;
}

double Ssim(const at::Tensor& pred, const at::Tensor& gt, SsimConvention convention) {
  return Ssim(pred, gt, SsimParamsFor(convention));
}

}  // namespace wsnerf
