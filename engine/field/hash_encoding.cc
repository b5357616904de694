#include "engine/field/hash_encoding.h"

#include "core/error.h"

#include <ATen/Parallel.h>
#include <torch/csrc/autograd/custom_function.h>

#include <algorithm>
#include <cmath>

namespace wsnerf {

void HashEncodingOptions::Check() const {
  WSNERF_USER_CHECK(num_levels >= 1 && num_levels <= 64,
                    "hash encoding: num_levels must be in [1, 64], got ", num_levels);
  WSNERF_USER_CHECK(features_per_level == 1 || features_per_level == 2 ||
                        features_per_level == 4 || features_per_level == 8,
                    "hash encoding: features_per_level must be 1, 2, 4 or 8, got ",
                    features_per_level);
  WSNERF_USER_CHECK(log2_table_size >= 4 && log2_table_size <= 26,
                    "hash encoding: log2_table_size must be in [4, 26], got ", log2_table_size);
  WSNERF_USER_CHECK(base_resolution >= 2, "hash encoding: base_resolution must be >= 2, got ",
                    base_resolution);
  WSNERF_USER_CHECK(std::isfinite(max_resolution) && max_resolution >= base_resolution,
                    "hash encoding: max_resolution must be >= base_resolution, got ",
                    max_resolution);
  WSNERF_USER_CHECK(per_level_scale == 0 || (per_level_scale >= 1 && per_level_scale <= 4),
                    "hash encoding: per_level_scale must be 0 (derived) or in [1, 4], got ",
                    per_level_scale);
  WSNERF_USER_CHECK(init_scale >= 0 && init_scale < 1,
                    "hash encoding: init_scale must be in [0, 1), got ", init_scale);
  const double top = base_resolution * std::pow(PerLevelScale(), num_levels - 1);
  WSNERF_USER_CHECK(top < 1e6, "hash encoding: finest resolution ", top, " is too large");
}

double HashEncodingOptions::PerLevelScale() const {
  if (per_level_scale > 0) return per_level_scale;
  if (num_levels == 1) return 1.0;
  return std::exp((std::log(max_resolution) - std::log(double(base_resolution))) /
                  (num_levels - 1));
}

HashGridLayout MakeHashGridLayout(const HashEncodingOptions& options) {
  options.Check();
  HashGridLayout layout;
  layout.num_levels = options.num_levels;
  layout.features_per_level = options.features_per_level;
  const int64_t max_params = int64_t(1) << options.log2_table_size;
  const float log2_b = std::log2(float(options.PerLevelScale()));
  int64_t offset = 0;
  for (int l = 0; l < options.num_levels; ++l) {
    // tcnn grid_scale / grid_resolution, in float32.
    const float scale = std::exp2(float(l) * log2_b) * float(options.base_resolution) - 1.0f;
    const int64_t res = int64_t(std::ceil(scale)) + 1;
    const int64_t dense = res * res * res;
    int64_t size = std::min(dense, max_params);
    size = (size + 7) / 8 * 8;  // next_multiple(., 8)
    size = std::min(size, max_params);
    layout.scales.push_back(scale);
    layout.resolutions.push_back(res);
    layout.sizes.push_back(size);
    layout.offsets.push_back(offset);
    layout.hashed.push_back(dense > size);
    offset += size;
  }
  layout.offsets.push_back(offset);
  return layout;
}

at::Tensor InitHashTable(const HashGridLayout& layout, double init_scale) {
  return at::empty({layout.TotalEntries(), layout.features_per_level}, at::kFloat)
      .uniform_(-init_scale, init_scale);
}

namespace {

constexpr uint32_t kPrime1 = 2654435761u;
constexpr uint32_t kPrime2 = 805459861u;

struct LevelInfo {
  float scale;
  uint32_t res;
  uint32_t size;
  int64_t offset;
  bool hashed;
};

std::vector<LevelInfo> Levels(const HashGridLayout& layout) {
  std::vector<LevelInfo> levels(layout.num_levels);
  for (int l = 0; l < layout.num_levels; ++l) {
    levels[l] = {layout.scales[l], uint32_t(layout.resolutions[l]), uint32_t(layout.sizes[l]),
                 layout.offsets[l], bool(layout.hashed[l])};
  }
  return levels;
}

// Per level and point: the 8 corner rows (absolute), weights, and the fractional parts.
template <typename scalar_t>
struct Corners {
  int64_t row[8];
  scalar_t weight[8];
  scalar_t w[3];
  bool inside[3];
};

// Hashed levels are processed in groups of kAhead points: the corners of the whole group are
// computed and their rows prefetched before any is read, so that the cache misses of the fine
// levels overlap (measured on 2^17 tables, groups of 32 vs none: forward ~2.5x, backward
// ~2.5x faster).
constexpr int64_t kAhead = 32;

// tcnn grid_index for the 8 corners g + bits(c): dense c0 + c1 res + c2 res^2, or the coherent
// prime hash (uint32 wrap-around); then % T_l. Hashed levels have T_l = 2^k (a mask); dense
// indices exceed T_l only on the far faces. Inputs are clamped to [0,1], so p >= 0.5 and the
// integer conversion is the floor (std::floor would be a libm call on baseline x86-64).
template <typename scalar_t>
inline void ComputeCorners(const LevelInfo& lv, const scalar_t x[3], Corners<scalar_t>& out) {
  uint32_t g[3];
  for (int d = 0; d < 3; ++d) {
    const scalar_t p = x[d] * scalar_t(lv.scale) + scalar_t(0.5);
    const int gi = int(p);
    g[d] = uint32_t(gi);
    out.w[d] = p - scalar_t(gi);
  }
  const scalar_t a[2][3] = {{scalar_t(1) - out.w[0], scalar_t(1) - out.w[1], scalar_t(1) - out.w[2]},
                            {out.w[0], out.w[1], out.w[2]}};
  uint32_t index[8];
  if (lv.hashed) {
    const uint32_t hx[2] = {g[0], g[0] + 1};
    const uint32_t hy[2] = {g[1] * kPrime1, (g[1] + 1) * kPrime1};
    const uint32_t hz[2] = {g[2] * kPrime2, (g[2] + 1) * kPrime2};
    const uint32_t mask = lv.size - 1;
    for (int c = 0; c < 8; ++c) index[c] = (hx[c & 1] ^ hy[(c >> 1) & 1] ^ hz[(c >> 2) & 1]) & mask;
  } else {
    const uint32_t r = lv.res;
    const uint32_t base = g[0] + (g[1] + g[2] * r) * r;
    const uint32_t step[8] = {0, 1, r, r + 1, r * r, r * r + 1, r * r + r, r * r + r + 1};
    for (int c = 0; c < 8; ++c) {
      const uint32_t i = base + step[c];
      index[c] = i < lv.size ? i : i % lv.size;
    }
  }
  for (int c = 0; c < 8; ++c) {
    out.weight[c] = a[c & 1][0] * a[(c >> 1) & 1][1] * a[(c >> 2) & 1][2];
    out.row[c] = lv.offset + index[c];
  }
}

template <typename scalar_t>
inline void LoadClamped(const scalar_t* pos, scalar_t x[3], bool inside[3]) {
  for (int d = 0; d < 3; ++d) {
    const scalar_t v = pos[d];
    inside[d] = v >= scalar_t(0) && v <= scalar_t(1);
    x[d] = std::min(std::max(v, scalar_t(0)), scalar_t(1));
  }
}

// Loop order: level-outer, point-inner within each thread's block of points, so that one
// level's table (the random accesses) stays in cache while the output is written with a
// constant stride (prefetch-friendly). Measured ~3x faster than point-outer for 2^17 tables.
template <typename scalar_t, int F>
void ForwardKernel(const at::Tensor& positions, const at::Tensor& table,
                   const std::vector<LevelInfo>& levels, at::Tensor& output) {
  const int64_t n = positions.size(0);
  const int num_levels = int(levels.size());
  const scalar_t* pos = positions.data_ptr<scalar_t>();
  const scalar_t* tab = table.data_ptr<scalar_t>();
  scalar_t* out = output.data_ptr<scalar_t>();
  constexpr int64_t kBlock = 16384;
  at::parallel_for(0, n, 2048, [&](int64_t begin, int64_t end) {
    for (int64_t b0 = begin; b0 < end; b0 += kBlock) {
      const int64_t b1 = std::min(end, b0 + kBlock);
      for (int l = 0; l < num_levels; ++l) {
        const LevelInfo& lv = levels[l];
        // One point: trilinear interpolation of the 8 corner rows.
        auto interpolate = [&](int64_t i, const Corners<scalar_t>& cs) {
          scalar_t acc[F] = {};
          for (int c = 0; c < 8; ++c) {
            const scalar_t* t = tab + cs.row[c] * F;
            for (int f = 0; f < F; ++f) acc[f] += cs.weight[c] * t[f];
          }
          scalar_t* o = out + i * num_levels * F + l * F;
          for (int f = 0; f < F; ++f) o[f] = acc[f];
        };
        if (!lv.hashed) {
          // Dense levels are small and cache resident: the plain loop is fastest.
          Corners<scalar_t> cs;
          for (int64_t i = b0; i < b1; ++i) {
            scalar_t x[3];
            LoadClamped(pos + 3 * i, x, cs.inside);
            ComputeCorners(lv, x, cs);
            interpolate(i, cs);
          }
          continue;
        }
        // Hashed levels: groups of kAhead points; all corners of a group are computed and
        // prefetched before any is read, overlapping the cache misses.
        Corners<scalar_t> group[kAhead];
        for (int64_t g0 = b0; g0 < b1; g0 += kAhead) {
          const int64_t count = std::min(kAhead, b1 - g0);
          for (int64_t k = 0; k < count; ++k) {
            scalar_t x[3];
            LoadClamped(pos + 3 * (g0 + k), x, group[k].inside);
            ComputeCorners(lv, x, group[k]);
            for (int c = 0; c < 8; ++c) __builtin_prefetch(tab + group[k].row[c] * F, 0, 1);
          }
          for (int64_t k = 0; k < count; ++k) interpolate(g0 + k, group[k]);
        }
      }
    }
  });
}

// d out / d x of one point at one level: d out / d w_d = sum_c (sign_d(c) prod_{e != d}
// factor_e(c)) <table_c, g>, times the level's scale; zero outside the unit cube.
template <typename scalar_t, int F>
inline void PositionGradient(const scalar_t* tab, const scalar_t* gl, const Corners<scalar_t>& cs,
                             scalar_t s, scalar_t v[3]) {
  const scalar_t a[2][3] = {{scalar_t(1) - cs.w[0], scalar_t(1) - cs.w[1], scalar_t(1) - cs.w[2]},
                            {cs.w[0], cs.w[1], cs.w[2]}};
  scalar_t dw[3] = {0, 0, 0};
  for (int c = 0; c < 8; ++c) {
    const scalar_t* t = tab + cs.row[c] * F;
    scalar_t dot = 0;
    for (int f = 0; f < F; ++f) dot += t[f] * gl[f];
    const int b0 = c & 1, b1 = (c >> 1) & 1, b2 = (c >> 2) & 1;
    dw[0] += (b0 ? dot : -dot) * a[b1][1] * a[b2][2];
    dw[1] += (b1 ? dot : -dot) * a[b0][0] * a[b2][2];
    dw[2] += (b2 ? dot : -dot) * a[b0][0] * a[b1][1];
  }
  for (int d = 0; d < 3; ++d) v[d] = cs.inside[d] ? dw[d] * s : scalar_t(0);
}

// Backward. The levels are split into chunks (as many as threads); chunk k owns the table rows
// of its levels (disjoint: no races) and visits the points in order, so the table gradient does
// not depend on the thread count. Within a chunk the loop is level-outer (the level's table and
// gradient rows stay in cache).
// The position gradient is each point's sum over the levels, added in level order whatever the
// thread count (issue 14: a sum of per-chunk partial sums moved bad-nerf's pose gradients, and
// its PSNR by ~1e-6 dB, with the thread count): chunk 0 adds its levels straight into the
// result; every level of the other chunks writes its own [N,3] slab, and the slabs are added in
// level order afterwards (points split over threads). One thread: one fused pass, no slabs.
// Cost: (L - levels of chunk 0) x N x 3 values of memory, the same traffic as per-chunk buffers.
template <typename scalar_t, int F>
void BackwardKernel(const at::Tensor& positions, const at::Tensor& table,
                    const std::vector<LevelInfo>& levels, const at::Tensor& grad_output,
                    at::Tensor& grad_table, at::Tensor* grad_positions) {
  const int64_t n = positions.size(0);
  const int num_levels = int(levels.size());
  const int num_chunks = std::max(1, std::min(at::get_num_threads(), num_levels));
  const scalar_t* pos = positions.data_ptr<scalar_t>();
  const scalar_t* tab = table.data_ptr<scalar_t>();
  const scalar_t* go = grad_output.data_ptr<scalar_t>();
  scalar_t* gt = grad_table.data_ptr<scalar_t>();
  const bool need_pos = grad_positions != nullptr;
  // Levels [0, first_slab_level) (chunk 0) accumulate into dpos; level l >= first_slab_level
  // writes slab l - first_slab_level.
  const int first_slab_level = num_levels / num_chunks;
  at::Tensor dpos, slabs;
  if (need_pos) {
    dpos = at::zeros({n, 3}, positions.options());
    if (first_slab_level < num_levels) {
      slabs = at::empty({num_levels - first_slab_level, n, 3}, positions.options());
    }
  }
  scalar_t* dpos_data = need_pos ? dpos.data_ptr<scalar_t>() : nullptr;
  scalar_t* slab_data = slabs.defined() ? slabs.data_ptr<scalar_t>() : nullptr;
  at::parallel_for(0, num_chunks, 1, [&](int64_t kbegin, int64_t kend) {
    for (int64_t k = kbegin; k < kend; ++k) {
      const int l0 = int(k * num_levels / num_chunks);
      const int l1 = int((k + 1) * num_levels / num_chunks);
      for (int l = l0; l < l1; ++l) {
        const LevelInfo& lv = levels[l];
        const scalar_t s = scalar_t(lv.scale);
        const bool accumulate_direct = l < first_slab_level;
        scalar_t* dp = !need_pos           ? nullptr
                       : accumulate_direct ? dpos_data
                                           : slab_data + int64_t(l - first_slab_level) * n * 3;
        // One point: scatter into this level's gradient rows (owned by this chunk) and the
        // position gradient of the level.
        auto accumulate = [&](int64_t i, const Corners<scalar_t>& cs) {
          const scalar_t* gl = go + i * num_levels * F + l * F;
          for (int c = 0; c < 8; ++c) {
            scalar_t* t = gt + cs.row[c] * F;
            for (int f = 0; f < F; ++f) t[f] += cs.weight[c] * gl[f];
          }
          if (dp) {
            scalar_t v[3];
            PositionGradient<scalar_t, F>(tab, gl, cs, s, v);
            scalar_t* o = dp + 3 * i;
            if (accumulate_direct) {
              for (int d = 0; d < 3; ++d) o[d] += v[d];
            } else {
              for (int d = 0; d < 3; ++d) o[d] = v[d];
            }
          }
        };
        if (!lv.hashed) {
          Corners<scalar_t> cs;
          for (int64_t i = 0; i < n; ++i) {
            scalar_t x[3];
            LoadClamped(pos + 3 * i, x, cs.inside);
            ComputeCorners(lv, x, cs);
            accumulate(i, cs);
          }
          continue;
        }
        // Hashed levels: groups of kAhead points, corners computed and prefetched first.
        Corners<scalar_t> group[kAhead];
        for (int64_t g0 = 0; g0 < n; g0 += kAhead) {
          const int64_t count = std::min(kAhead, n - g0);
          for (int64_t k = 0; k < count; ++k) {
            scalar_t x[3];
            LoadClamped(pos + 3 * (g0 + k), x, group[k].inside);
            ComputeCorners(lv, x, group[k]);
            for (int c = 0; c < 8; ++c) {
              __builtin_prefetch(gt + group[k].row[c] * F, 1, 1);
              if (dp) __builtin_prefetch(tab + group[k].row[c] * F, 0, 1);
            }
          }
          for (int64_t k = 0; k < count; ++k) accumulate(g0 + k, group[k]);
        }
      }
    }
  });
  if (!need_pos) return;
  if (slab_data != nullptr) {
    const int64_t num_slabs = num_levels - first_slab_level;
    // Blocks of points (cache resident) with the slabs outer: one stream at a time.
    constexpr int64_t kSumBlock = 2048;
    at::parallel_for(0, n, kSumBlock, [&](int64_t begin, int64_t end) {
      for (int64_t b0 = begin; b0 < end; b0 += kSumBlock) {
        const int64_t b1 = std::min(end, b0 + kSumBlock);
        for (int64_t j = 0; j < num_slabs; ++j) {
          const scalar_t* q = slab_data + j * n * 3;
          for (int64_t e = 3 * b0; e < 3 * b1; ++e) dpos_data[e] += q[e];
        }
      }
    });
  }
  *grad_positions = dpos;
}

template <typename scalar_t>
void DispatchForward(int F, const at::Tensor& p, const at::Tensor& t,
                     const std::vector<LevelInfo>& lv, at::Tensor& out) {
  switch (F) {
    case 1: return ForwardKernel<scalar_t, 1>(p, t, lv, out);
    case 2: return ForwardKernel<scalar_t, 2>(p, t, lv, out);
    case 4: return ForwardKernel<scalar_t, 4>(p, t, lv, out);
    case 8: return ForwardKernel<scalar_t, 8>(p, t, lv, out);
  }
  WSNERF_CHECK(false, "unsupported features_per_level ", F);
}

template <typename scalar_t>
void DispatchBackward(int F, const at::Tensor& p, const at::Tensor& t,
                      const std::vector<LevelInfo>& lv, const at::Tensor& go, at::Tensor& gt,
                      at::Tensor* gp) {
  switch (F) {
    case 1: return BackwardKernel<scalar_t, 1>(p, t, lv, go, gt, gp);
    case 2: return BackwardKernel<scalar_t, 2>(p, t, lv, go, gt, gp);
    case 4: return BackwardKernel<scalar_t, 4>(p, t, lv, go, gt, gp);
    case 8: return BackwardKernel<scalar_t, 8>(p, t, lv, go, gt, gp);
  }
  WSNERF_CHECK(false, "unsupported features_per_level ", F);
}

void CheckInputs(const at::Tensor& positions, const at::Tensor& table,
                 const HashGridLayout& layout) {
  WSNERF_CHECK(positions.dim() == 2 && positions.size(1) == 3, "positions must be [N,3]");
  WSNERF_CHECK(table.dim() == 2 && table.size(0) == layout.TotalEntries() &&
                   table.size(1) == layout.features_per_level,
               "hash table must be [", layout.TotalEntries(), ",", layout.features_per_level,
               "], got ", table.sizes());
  WSNERF_CHECK(positions.scalar_type() == table.scalar_type(),
               "positions and table must have the same dtype");
}

class HashEncodeFunction : public torch::autograd::Function<HashEncodeFunction> {
 public:
  static at::Tensor forward(torch::autograd::AutogradContext* ctx, const at::Tensor& positions,
                            const at::Tensor& table, const HashGridLayout* layout) {
    at::Tensor p = positions.contiguous();
    at::Tensor t = table.contiguous();
    const std::vector<LevelInfo> levels = Levels(*layout);
    at::Tensor out = at::empty({p.size(0), layout->num_levels * layout->features_per_level},
                               p.options());
    AT_DISPATCH_FLOATING_TYPES(p.scalar_type(), "HashEncodeForward", [&] {
      DispatchForward<scalar_t>(layout->features_per_level, p, t, levels, out);
    });
    ctx->save_for_backward({p, t});
    // Copy of the layout so that backward never depends on the caller's lifetime.
    ctx->saved_data["scales"] = std::vector<double>(layout->scales.begin(), layout->scales.end());
    ctx->saved_data["resolutions"] = layout->resolutions;
    ctx->saved_data["sizes"] = layout->sizes;
    ctx->saved_data["offsets"] = layout->offsets;
    ctx->saved_data["features"] = int64_t(layout->features_per_level);
    return out;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const at::Tensor& p = saved[0];
    const at::Tensor& t = saved[1];
    HashGridLayout layout;
    for (double s : ctx->saved_data["scales"].toDoubleVector()) layout.scales.push_back(float(s));
    layout.resolutions = ctx->saved_data["resolutions"].toIntVector();
    layout.sizes = ctx->saved_data["sizes"].toIntVector();
    layout.offsets = ctx->saved_data["offsets"].toIntVector();
    layout.num_levels = int(layout.scales.size());
    layout.features_per_level = int(ctx->saved_data["features"].toInt());
    for (int l = 0; l < layout.num_levels; ++l) {
      const int64_t r = layout.resolutions[l];
      layout.hashed.push_back(r * r * r > layout.sizes[l]);
    }
    const std::vector<LevelInfo> levels = Levels(layout);
    at::Tensor go = grads[0].contiguous();
    at::Tensor grad_table;
    at::Tensor grad_positions;
    const bool need_pos = ctx->needs_input_grad(0);
    if (ctx->needs_input_grad(1) || need_pos) {
      grad_table = at::zeros_like(t);
      AT_DISPATCH_FLOATING_TYPES(p.scalar_type(), "HashEncodeBackward", [&] {
        DispatchBackward<scalar_t>(layout.features_per_level, p, t, levels, go, grad_table,
                                   need_pos ? &grad_positions : nullptr);
      });
      if (!ctx->needs_input_grad(1)) grad_table = at::Tensor();
    }
    return {grad_positions, grad_table, at::Tensor()};
  }
};

}  // namespace

at::Tensor HashEncode(const at::Tensor& positions, const at::Tensor& table,
                      const HashGridLayout& layout) {
  CheckInputs(positions, table, layout);
  // The fused kernel is CPU-only; other devices (a CUDA libtorch) run the generic-ATen
  // reference composition, which gives the same values and gradients.
  if (!positions.device().is_cpu() || !table.device().is_cpu()) {
    return HashEncodeReference(positions, table, layout);
  }
  return HashEncodeFunction::apply(positions, table, &layout);
}

at::Tensor HashEncodeReference(const at::Tensor& positions, const at::Tensor& table,
                               const HashGridLayout& layout) {
  CheckInputs(positions, table, layout);
  const int64_t n = positions.size(0);
  const int64_t F = layout.features_per_level;
  at::Tensor x = at::clamp(positions, 0, 1);
  // Corner offsets: bit d of corner c selects +1 in dimension d.
  at::Tensor offsets = at::tensor({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 0, 0, 1, 1, 0, 1, 0, 1, 1,
                                   1, 1, 1},
                                  at::kLong)
                           .view({8, 3})
                           .to(positions.device());
  at::Tensor bits = offsets.to(positions.scalar_type());
  std::vector<at::Tensor> outs;
  for (int l = 0; l < layout.num_levels; ++l) {
    at::Tensor p = x * double(layout.scales[l]) + 0.5;
    at::Tensor g = at::floor(p);
    at::Tensor w = p - g;  // floor has zero gradient: dw/dp = 1
    at::Tensor c = g.to(at::kLong).unsqueeze(1) + offsets.unsqueeze(0);  // [N,8,3]
    at::Tensor c0 = c.select(2, 0), c1 = c.select(2, 1), c2 = c.select(2, 2);
    const int64_t size = layout.sizes[l];
    at::Tensor index;
    if (layout.hashed[l]) {
      index = at::bitwise_xor(at::bitwise_xor(c0, c1 * int64_t(kPrime1)), c2 * int64_t(kPrime2));
      index = at::bitwise_and(index, int64_t(0xffffffff)).remainder(size);
    } else {
      const int64_t r = layout.resolutions[l];
      index = (c0 + c1 * r + c2 * (r * r)).remainder(size);
    }
    index = index + layout.offsets[l];
    // Weights: prod_d (bit ? w_d : 1 - w_d).
    at::Tensor wu = w.unsqueeze(1);                            // [N,1,3]
    at::Tensor factors = bits * wu + (1 - bits) * (1 - wu);    // [N,8,3]
    at::Tensor weights = factors.prod(2);                      // [N,8]
    at::Tensor feats = table.index_select(0, index.reshape({-1})).view({n, 8, F});
    outs.push_back((feats * weights.unsqueeze(2)).sum(1));
  }
  return at::cat(outs, 1);
}

}  // namespace wsnerf
