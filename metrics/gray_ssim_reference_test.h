#pragma once
// Test-only: a direct, per-pixel SSIM of one gray channel, written from the definitions of
// MATLAB's Wang ssim_index.m (rgb2gray of the 8-bit image, fspecial('gaussian', 11, 1.5),
// filter2(..., 'valid'), population moments, L = 255, K = 0.01 / 0.03) and of pyiqa's `ssim`
// (Y of YIQ, x255 rounded, ReLU on the contrast-structure map). It shares nothing with
// metrics/ssim.cc (no SsimParams, no OpenCV filtering): every window is summed explicitly, so
// ssim_matlab can be checked against it (ssim_test.cc, calibration_test.cc), and the
// calibration CSV's pyiqa_ssim_Y row checks this reference itself.

#include <ATen/ATen.h>

#include <array>
#include <cmath>
#include <vector>

namespace wsnerf {
namespace testing {

struct GraySsimReference {
  std::array<double, 3> rgb_to_gray;  // weights of round(255 R), round(255 G), round(255 B)
  bool relu_cs = false;
};

// MATLAB rgb2gray (rgb2ntsc's first row as MATLAB stores it); uint8 output is rounded half
// away from zero.
inline GraySsimReference MatlabSsimIndex() {
  return {{0.298936021293776, 0.587043074451121, 0.114020904255103}, false};
}
// pyiqa ssim_arch.py with test_y_channel=True, color_space='yiq'.
inline GraySsimReference PyiqaSsimY() { return {{0.299, 0.587, 0.114}, true}; }

// a, b: HxWx3 (or HxWx1) tensors in [0,1].
inline double ReferenceGraySsim(const at::Tensor& a, const at::Tensor& b,
                                const GraySsimReference& ref) {
  const int64_t h = a.size(0), w = a.size(1), c = a.size(2);
  auto gray = [&](const at::Tensor& t) {
    at::Tensor d = t.to(at::kDouble).contiguous();
    auto acc = d.accessor<double, 3>();
    std::vector<double> g(h * w);
    for (int64_t i = 0; i < h; ++i) {
      for (int64_t j = 0; j < w; ++j) {
        double v = 0;
        if (c == 1) {
          v = std::round(255.0 * acc[i][j][0]);
        } else {
          for (int k = 0; k < 3; ++k) v += ref.rgb_to_gray[k] * std::round(255.0 * acc[i][j][k]);
        }
        g[i * w + j] = std::round(v);
      }
    }
    return g;
  };
  const std::vector<double> x = gray(a), y = gray(b);
  // fspecial('gaussian', 11, 1.5): exp(-(u^2 + v^2) / (2 sigma^2)), normalised over the 11x11.
  double win[11][11];
  double total = 0;
  for (int u = 0; u < 11; ++u) {
    for (int v = 0; v < 11; ++v) {
      win[u][v] = std::exp(-((u - 5.0) * (u - 5.0) + (v - 5.0) * (v - 5.0)) / (2 * 1.5 * 1.5));
      total += win[u][v];
    }
  }
  const double c1 = (0.01 * 255) * (0.01 * 255), c2 = (0.03 * 255) * (0.03 * 255);
  double sum = 0;
  int64_t n = 0;
  for (int64_t i = 0; i + 11 <= h; ++i) {  // 'valid': the window's top-left corner
    for (int64_t j = 0; j + 11 <= w; ++j) {
      double mx = 0, my = 0, sxx = 0, syy = 0, sxy = 0;
      for (int u = 0; u < 11; ++u) {
        for (int v = 0; v < 11; ++v) {
          const double wt = win[u][v] / total;
          const double xv = x[(i + u) * w + j + v], yv = y[(i + u) * w + j + v];
          mx += wt * xv;
          my += wt * yv;
          sxx += wt * xv * xv;
          syy += wt * yv * yv;
          sxy += wt * xv * yv;
        }
      }
      const double vx = sxx - mx * mx, vy = syy - my * my, vxy = sxy - mx * my;
      double cs = (2 * vxy + c2) / (vx + vy + c2);
      if (ref.relu_cs && cs < 0) cs = 0;
      sum += (2 * mx * my + c1) / (mx * mx + my * my + c1) * cs;
      ++n;
    }
  }
  return sum / n;
}

}  // namespace testing
}  // namespace wsnerf
