#include "engine/field/contraction.h"

#include "core/error.h"

namespace wsnerf {

ContractionType ParseContractionType(const std::string& name, const std::string& context) {
  return ParseEnum<ContractionType>(name, context);
}

const char* ContractionTypeName(ContractionType type) {
  return EnumName(type);
}

void ContractionOptions::Check() const {
  for (int d = 0; d < 3; ++d) {
    WSNERF_USER_CHECK(std::isfinite(center[d]), "contraction.center[", d, "] is not finite");
    WSNERF_USER_CHECK(std::isfinite(half_extent[d]) && half_extent[d] > 0,
                      "contraction.half_extent[", d, "] must be > 0, got ", half_extent[d]);
  }
}

at::Tensor Contract(const at::Tensor& positions, const ContractionOptions& options) {
  WSNERF_CHECK(positions.dim() == 2 && positions.size(1) == 3, "positions must be [N,3]");
  at::Tensor center = at::tensor({options.center[0], options.center[1], options.center[2]},
                                 at::kDouble).to(positions.device(), positions.scalar_type());
  at::Tensor half = at::tensor({options.half_extent[0], options.half_extent[1],
                                options.half_extent[2]}, at::kDouble)
                        .to(positions.device(), positions.scalar_type());
  at::Tensor p = (positions - center) / half;
  if (options.Type() == ContractionType::kMipNerf360) {
    // n <= 1: scale exactly 1 (clamp keeps 1/n finite and its gradient zero there).
    at::Tensor n = at::clamp_min(p.abs().amax(1, /*keepdim=*/true), 1.0);
    p = p * ((2.0 - 1.0 / n) / n);
    return (p * 0.5 + 1.0) * 0.5;
  }
  return (p + 1.0) * 0.5;
}

}  // namespace wsnerf
