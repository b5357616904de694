#pragma once
// Scene contraction: maps world positions into the unit cube [0,1]^3 where the hash grid and the
// occupancy grid live. Positions are first normalized by the scene box, x' = (x - center) /
// half_extent, then
//   kAabb:       u = (x' + 1) / 2 (points outside the box fall outside [0,1] and are skipped),
//   kMipNerf360: mip-NeRF-360 contraction with the L-infinity norm (as nerfacc/nerfstudio for
//                unbounded scenes): c(x') = x' if |x'|_inf <= 1 else (2 - 1/|x'|_inf) x'/|x'|_inf,
//                then u = (c / 2 + 1) / 2, so the box maps to [0.25,0.75]^3 and infinity to the
//                cube faces. This is the contraction we use for forward-facing scenes (the
//                config records it).

#include <ATen/ATen.h>

#include <array>
#include <cmath>
#include <string>
#include "core/enum_names.h"

namespace wsnerf {

enum class ContractionType { kAabb, kMipNerf360 };
WSNERF_ENUM_NAMES(ContractionType, {
    {ContractionType::kAabb, "aabb"}, {ContractionType::kMipNerf360, "mipnerf360"}})
// "aabb" | "mipnerf360" (the config's contraction.type); UserError naming `context` otherwise.
ContractionType ParseContractionType(const std::string& name,
                                     const std::string& context = "contraction.type");
const char* ContractionTypeName(ContractionType type);

struct ContractionOptions {
  ContractionType type = ContractionType::kMipNerf360;
  // Centre of the scene box (world units).
  std::array<double, 3> center = {0, 0, 0};
  // Half extent of the scene box per axis (world units, > 0).
  std::array<double, 3> half_extent = {1, 1, 1};

  void Check() const;
  ContractionType Type() const { return type; }
};

// Differentiable (libtorch ops) contraction of [N,3] world positions to [N,3] unit-cube coords.
at::Tensor Contract(const at::Tensor& positions, const ContractionOptions& options);

// Scalar version used inside the fused kernels (same formula).
template <typename T>
inline void ContractPoint(const T x[3], ContractionType type, const double center[3],
                          const double half_extent[3], T u[3]) {
  T p[3];
  for (int d = 0; d < 3; ++d) p[d] = (x[d] - T(center[d])) / T(half_extent[d]);
  if (type == ContractionType::kMipNerf360) {
    T n = std::max(std::abs(p[0]), std::max(std::abs(p[1]), std::abs(p[2])));
    if (n > T(1)) {
      T s = (T(2) - T(1) / n) / n;
      for (int d = 0; d < 3; ++d) p[d] *= s;
    }
    for (int d = 0; d < 3; ++d) u[d] = (p[d] * T(0.5) + T(1)) * T(0.5);
  } else {
    for (int d = 0; d < 3; ++d) u[d] = (p[d] + T(1)) * T(0.5);
  }
}

}  // namespace wsnerf
