#include "metrics/ssim.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <vector>

#include "core/error.h"
#include "metrics/psnr.h"

namespace wsnerf {

std::string SsimConventionName(SsimConvention convention) {
  switch (convention) {
    case SsimConvention::kDeblurNerf: return "ssim_deblurnerf";
    case SsimConvention::kGauss: return "ssim_gauss";
    case SsimConvention::kMatlab: return "ssim_matlab";
  }
  return "?";
}

SsimConvention ParseSsimConvention(const std::string& name) {
  if (name == "ssim_deblurnerf") return SsimConvention::kDeblurNerf;
  if (name == "ssim_gauss") return SsimConvention::kGauss;
  if (name == "ssim_matlab") return SsimConvention::kMatlab;
  throw UserError("unknown SSIM convention '" + name +
                  "' (known: ssim_deblurnerf, ssim_gauss, ssim_matlab)");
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

std::vector<cv::Mat> ToChannels(const at::Tensor& hwc, const SsimParams& p) {
  at::Tensor t = hwc.to(at::kCPU, at::kDouble).contiguous();
  const int h = static_cast<int>(t.size(0));
  const int w = static_cast<int>(t.size(1));
  const int c = static_cast<int>(t.size(2));
  const double* src = t.data_ptr<double>();
  std::vector<cv::Mat> out;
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
    out.push_back(gray);
    return out;
  }
  for (int k = 0; k < c; ++k) {
    cv::Mat m(h, w, CV_64F);
    for (int y = 0; y < h; ++y) {
      double* row = m.ptr<double>(y);
      const double* s = src + static_cast<int64_t>(y) * w * c + k;
      for (int x = 0; x < w; ++x) {
        double v = p.value_scale * s[static_cast<int64_t>(x) * c] + p.value_offset;
        if (p.round_values) v = std::round(v);
        row[x] = v;
      }
    }
    out.push_back(m);
  }
  return out;
}

cv::Mat Kernel1d(const SsimParams& p) {
  cv::Mat k(p.window_size, 1, CV_64F);
  const int r = p.window_size / 2;
  double sum = 0.0;
  for (int i = 0; i < p.window_size; ++i) {
    const double x = i - r;
    const double v = p.window == SsimParams::Window::kUniform
                         ? 1.0
                         : std::exp(-(x * x) / (2.0 * p.sigma * p.sigma));
    k.at<double>(i) = v;
    sum += v;
  }
  k /= sum;
  return k;
}

// Mean SSIM of one channel.
double ChannelSsim(const cv::Mat& x, const cv::Mat& y, const SsimParams& p, const cv::Mat& kernel) {
  int border = cv::BORDER_REFLECT;  // irrelevant for the valid region, which is cropped below
  if (p.border == SsimParams::Border::kReflectSame) border = cv::BORDER_REFLECT_101;
  if (p.border == SsimParams::Border::kZeroSame) border = cv::BORDER_CONSTANT;
  auto filter = [&](const cv::Mat& in) {
    cv::Mat out;
    if (p.window == SsimParams::Window::kUniform) {
      cv::boxFilter(in, out, CV_64F, cv::Size(p.window_size, p.window_size), cv::Point(-1, -1),
                    true, border);
    } else {
      cv::sepFilter2D(in, out, CV_64F, kernel, kernel, cv::Point(-1, -1), 0.0, border);
    }
    return out;
  };
  const cv::Mat ux = filter(x);
  const cv::Mat uy = filter(y);
  const cv::Mat uxx = filter(x.mul(x));
  const cv::Mat uyy = filter(y.mul(y));
  const cv::Mat uxy = filter(x.mul(y));
  const double np = static_cast<double>(p.window_size) * p.window_size;
  const double cov_norm = p.sample_covariance ? np / (np - 1.0) : 1.0;
  const double c1 = (p.k1 * p.data_range) * (p.k1 * p.data_range);
  const double c2 = (p.k2 * p.data_range) * (p.k2 * p.data_range);
  const int r = p.border == SsimParams::Border::kValid ? p.window_size / 2 : 0;
  double sum = 0.0;
  for (int row = r; row < x.rows - r; ++row) {
    const double* pux = ux.ptr<double>(row);
    const double* puy = uy.ptr<double>(row);
    const double* puxx = uxx.ptr<double>(row);
    const double* puyy = uyy.ptr<double>(row);
    const double* puxy = uxy.ptr<double>(row);
    for (int col = r; col < x.cols - r; ++col) {
      const double mx = pux[col], my = puy[col];
      const double vx = cov_norm * (puxx[col] - mx * mx);
      const double vy = cov_norm * (puyy[col] - my * my);
      const double vxy = cov_norm * (puxy[col] - mx * my);
      const double luminance = (2.0 * mx * my + c1) / (mx * mx + my * my + c1);
      double cs = (2.0 * vxy + c2) / (vx + vy + c2);
      if (p.relu_cs && cs < 0.0) cs = 0.0;
      sum += luminance * cs;
    }
  }
  const double count = static_cast<double>(x.rows - 2 * r) * static_cast<double>(x.cols - 2 * r);
  return sum / count;
}

}  // namespace

double Ssim(const at::Tensor& pred, const at::Tensor& gt, const SsimParams& params) {
  params.Check();
  CheckSameImageShape(pred, gt, "ssim");
  WSNERF_USER_CHECK(pred.size(0) >= params.window_size && pred.size(1) >= params.window_size,
                    "ssim: image ", pred.size(0), "x", pred.size(1),
                    " is smaller than the ", params.window_size, "x", params.window_size,
                    " window");
  WSNERF_USER_CHECK(at::isfinite(pred).all().item<bool>() && at::isfinite(gt).all().item<bool>(),
                    "ssim: non-finite pixel values");
  const std::vector<cv::Mat> xs = ToChannels(pred, params);
  const std::vector<cv::Mat> ys = ToChannels(gt, params);
  const cv::Mat kernel = Kernel1d(params);
  std::vector<double> per_channel(xs.size());
  cv::parallel_for_(cv::Range(0, static_cast<int>(xs.size())), [&](const cv::Range& range) {
    for (int c = range.start; c < range.end; ++c) {
      per_channel[c] = ChannelSsim(xs[c], ys[c], params, kernel);
    }
  });
  double sum = 0.0;
  for (double v : per_channel) sum += v;
  return sum / static_cast<double>(per_channel.size());
}

double Ssim(const at::Tensor& pred, const at::Tensor& gt, SsimConvention convention) {
  return Ssim(pred, gt, SsimParamsFor(convention));
}

}  // namespace wsnerf
