#pragma once
// Multi-resolution hash-grid encoding with tiny-cuda-nn semantics (notes/architectures.md 5):
// per level l, scale_l = base * b^l - 1 (float32), res_l = ceil(scale_l) + 1, table size
// T_l = min(next_multiple(res_l^3, 8), 2^log2_table_size); dense indexing where T_l >= res_l^3,
// else the coherent prime hash (1, 2654435761, 805459861) XOR in uint32; index % T_l. Position
// p = x * scale_l + 0.5 per dimension, trilinear weights of the 8 corners. Output layout
// [level * F + f]. Inputs are clamped to [0,1].
//
// HashEncode is a fused CPU kernel (forward and backward, at::parallel_for, no atomics: the
// table gradient is accumulated with the levels partitioned over threads, the position gradient
// per level and added in level order, so results are bit-identical for every thread count).
// HashEncodeReference is the same operation composed of plain libtorch ops (parity tests and the
// benchmark baseline).

#include <ATen/ATen.h>

#include <cstdint>
#include <vector>

namespace wsnerf {

struct HashEncodingOptions {
  // Number of resolution levels L.
  int num_levels = 16;
  // Features per level F (tcnn supports 1, 2, 4, 8).
  int features_per_level = 2;
  // log2 of the maximum entries per level T (19 = tcnn default; use 14-17 on CPU).
  int log2_table_size = 19;
  // Coarsest resolution N_min.
  int base_resolution = 16;
  // Finest resolution N_max; the per-level scale is b = exp((ln N_max - ln N_min) / (L - 1)).
  double max_resolution = 2048;
  // When > 0, overrides the per-level scale b derived from max_resolution.
  double per_level_scale = 0;
  // Tables are initialized U(-init_scale, init_scale) (tcnn: 1e-4).
  double init_scale = 1e-4;

  void Check() const;
  // The b actually used.
  double PerLevelScale() const;
  int OutputDim() const { return num_levels * features_per_level; }
};

// Per-level geometry derived from the options (all values as tcnn computes them).
struct HashGridLayout {
  int num_levels = 0;
  int features_per_level = 0;
  std::vector<float> scales;          // scale_l (float32 as in tcnn)
  std::vector<int64_t> resolutions;   // res_l
  std::vector<int64_t> sizes;         // T_l
  std::vector<int64_t> offsets;       // first row of level l in the table; offsets[L] = total
  std::vector<bool> hashed;           // true where the level uses the hash
  int64_t TotalEntries() const { return offsets.empty() ? 0 : offsets.back(); }
};

HashGridLayout MakeHashGridLayout(const HashEncodingOptions& options);

// Fresh table [TotalEntries, F] float32, U(-init_scale, init_scale) from the default generator.
at::Tensor InitHashTable(const HashGridLayout& layout, double init_scale);

// positions: [N,3] in [0,1] (float or double, clamped), table: [TotalEntries, F] same dtype.
// Returns [N, L*F]. Differentiable w.r.t. table AND positions (fused backward).
at::Tensor HashEncode(const at::Tensor& positions, const at::Tensor& table,
                      const HashGridLayout& layout);

// The same operation from standard libtorch ops (autograd by libtorch).
at::Tensor HashEncodeReference(const at::Tensor& positions, const at::Tensor& table,
                               const HashGridLayout& layout);

}  // namespace wsnerf
