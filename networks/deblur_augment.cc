#include "networks/deblur_augment.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "networks/deblur_common.h"
#include "networks/proxy_degradation.h"

namespace wsnerf::deblur {

// Random crop + flips + transposition, identical for every tensor of a sample.
at::Tensor Augment(at::Tensor t, int flips) {
  if (flips & 1) t = t.flip({2});
  if (flips & 2) t = t.flip({1});
  if (flips & 4) t = t.transpose(1, 2);  // with the flips: the 8 rotations/reflections
  return t;
}

Batch MakeBatch(const DeblurData& data, const DeblurTrainingOptions& o, bool guided, uint64_t seed,
                int stage, int64_t step) {
  std::mt19937_64 rng(StreamSeed(seed, stage, static_cast<uint64_t>(step)));
  std::vector<at::Tensor> inputs, sharps;
  const int s = o.crop_size;
  for (int b = 0; b < o.batch_size; ++b) {
    const DeblurView& v = data.views[data.train[std::uniform_int_distribution<size_t>(
        0, data.train.size() - 1)(rng)]];
    const int64_t h = v.blurry.size(1), w = v.blurry.size(2);
    const int64_t y0 = std::uniform_int_distribution<int64_t>(0, h - s)(rng);
    const int64_t x0 = std::uniform_int_distribution<int64_t>(0, w - s)(rng);
    const int flips = o.augment ? static_cast<int>(rng() & 7) : 0;
    const uint64_t proxy_seed = rng();
    auto crop = [&](const at::Tensor& t) {
      return Augment(t.slice(1, y0, y0 + s).slice(2, x0, x0 + s), flips);
    };
    at::Tensor input = crop(v.blurry);
    if (guided) {
      at::Tensor render;
      if (v.render.defined()) {
        render = crop(v.render);
      } else {
        // Drawn on the crop plus a margin that covers the blur and warp reach (image borders
        // behave as in a full-image proxy), then cut to the crop.
        const int64_t m = static_cast<int64_t>(std::ceil(3 * o.proxy.blur_sigma_max) +
                                               std::ceil(o.proxy.shift_max + o.proxy.warp_max)) +
                          1;
        const int64_t ry0 = std::max<int64_t>(0, y0 - m), rx0 = std::max<int64_t>(0, x0 - m);
        const int64_t ry1 = std::min<int64_t>(h, y0 + s + m),
                      rx1 = std::min<int64_t>(w, x0 + s + m);
        const at::Tensor region = v.sharp.slice(1, ry0, ry1).slice(2, rx0, rx1).unsqueeze(0);
        const at::Tensor proxy = ProxyRender(region, o.proxy, proxy_seed)[0];
        render =
            Augment(proxy.slice(1, y0 - ry0, y0 - ry0 + s).slice(2, x0 - rx0, x0 - rx0 + s), flips);
      }
      input = at::cat({input, render}, 0);
    }
    inputs.push_back(input);
    sharps.push_back(crop(v.sharp));
  }
  return {at::stack(inputs).contiguous(), at::stack(sharps).contiguous()};
}

}  // namespace wsnerf::deblur
