#include "networks/proxy_degradation.h"

#include <ATen/CPUGeneratorImpl.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "core/error.h"
#include "networks/deblur_common.h"

namespace wsnerf {
namespace {

using deblur::CheckNonNegative;
using deblur::Mix;

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  const double u = std::uniform_real_distribution<double>(0.0, 1.0)(rng);  // always drawn
  return lo + (hi - lo) * u;
}

}  // namespace

void ProxyRenderOptions::Check() const {
  CheckNonNegative(blur_sigma_max, "proxy.blur_sigma_max");
  CheckNonNegative(shift_max, "proxy.shift_max");
  CheckNonNegative(warp_max, "proxy.warp_max");
  CheckNonNegative(gain_max, "proxy.gain_max");
  CheckNonNegative(noise_std_max, "proxy.noise_std_max");
  WSNERF_USER_CHECK(blur_sigma_max <= 8 && gain_max < 1 && noise_std_max <= 0.5,
                    "proxy: blur_sigma_max must be <= 8, gain_max < 1, noise_std_max <= 0.5");
}

at::Tensor ProxyRender(const at::Tensor& sharp, const ProxyRenderOptions& o, uint64_t seed) {
  WSNERF_CHECK(sharp.dim() == 4 && sharp.size(1) == 3, "ProxyRender: expected [N,3,H,W]");
  const int64_t n = sharp.size(0), h = sharp.size(2), w = sharp.size(3);
  std::vector<at::Tensor> out;
  for (int64_t i = 0; i < n; ++i) {
    std::mt19937_64 rng(Mix(seed + static_cast<uint64_t>(i)));
    at::Tensor img = sharp.slice(0, i, i + 1).to(at::kFloat);
    // Smooth warp + global shift, in pixels, as a sampling grid (align_corners=false).
    at::Tensor coarse = at::empty({1, 2, 4, 4}, at::kFloat);
    auto acc = coarse.accessor<float, 4>();
    const double sx = Uniform(rng, -o.shift_max, o.shift_max);
    const double sy = Uniform(rng, -o.shift_max, o.shift_max);
    for (int a = 0; a < 4; ++a) {
      for (int b = 0; b < 4; ++b) {
        acc[0][0][a][b] = static_cast<float>(sx + Uniform(rng, -o.warp_max, o.warp_max));
        acc[0][1][a][b] = static_cast<float>(sy + Uniform(rng, -o.warp_max, o.warp_max));
      }
    }
    if (o.shift_max > 0 || o.warp_max > 0) {
      const at::Tensor disp = at::upsample_bilinear2d(coarse, {h, w}, /*align_corners=*/true);
      const at::Tensor xs = (at::arange(w, at::kFloat) + 0.5) * (2.0 / w) - 1.0;
      const at::Tensor ys = (at::arange(h, at::kFloat) + 0.5) * (2.0 / h) - 1.0;
      const at::Tensor gx = xs.view({1, w}).expand({h, w}) + disp[0][0] * (2.0 / w);
      const at::Tensor gy = ys.view({h, 1}).expand({h, w}) + disp[0][1] * (2.0 / h);
      const at::Tensor grid = at::stack({gx, gy}, -1).unsqueeze(0);
      img = at::grid_sampler(img, grid, /*bilinear*/ 0, /*border*/ 1, /*align_corners=*/false);
    }
    const double sigma = Uniform(rng, 0.0, o.blur_sigma_max);
    if (sigma > 0.05) {
      const int64_t radius =
          std::min<int64_t>(static_cast<int64_t>(std::ceil(3 * sigma)), std::min(h, w) / 2 - 1);
      if (radius >= 1) {
        const at::Tensor t = at::arange(-radius, radius + 1, at::kFloat);
        at::Tensor k = at::exp(-t * t / (2 * sigma * sigma));
        k = k / k.sum();
        const at::Tensor kx = k.view({1, 1, 1, -1}).expand({3, 1, 1, 2 * radius + 1}).contiguous();
        const at::Tensor ky = k.view({1, 1, -1, 1}).expand({3, 1, 2 * radius + 1, 1}).contiguous();
        img = at::reflection_pad2d(img, {radius, radius, radius, radius});
        img = at::conv2d(img, kx, c10::nullopt, at::IntArrayRef{1}, at::IntArrayRef{0},
                         at::IntArrayRef{1}, 3);
        img = at::conv2d(img, ky, c10::nullopt, at::IntArrayRef{1}, at::IntArrayRef{0},
                         at::IntArrayRef{1}, 3);
      }
    }
    at::Tensor gain = at::empty({1, 3, 1, 1}, at::kFloat);
    for (int c = 0; c < 3; ++c) {
      gain.view(-1)[c] = static_cast<float>(1.0 + Uniform(rng, -o.gain_max, o.gain_max));
    }
    img = img * gain;
    const double noise = Uniform(rng, 0.0, o.noise_std_max);
    if (noise > 0) {
      at::Generator gen = at::make_generator<at::CPUGeneratorImpl>(rng());
      img = img + at::normal(0.0, noise, img.sizes(), gen);
    }
    out.push_back(img.clamp(0.0, 1.0));
  }
  return at::cat(out, 0).to(sharp.scalar_type());
}

}  // namespace wsnerf
