#include "engine/field/mixed_precision.h"

#include "core/error.h"

#include <ATen/Context.h>

#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#endif

namespace wsnerf {

std::string PrecisionName(Precision precision) {
  return EnumName(precision);
}

void CheckPrecisionName(const std::string& requested, const std::string& context) {
  WSNERF_USER_CHECK(requested == "auto" || requested == "bf16" || requested == "fp32", context,
                    " must be \"auto\", \"bf16\" or \"fp32\", got \"", requested, "\"");
}

bool CpuHasNativeBf16() {
#if defined(__x86_64__) || defined(__i386__)
  static const bool has = [] {
    unsigned a = 0, b = 0, c = 0, d = 0;
    if (!__get_cpuid(1, &a, &b, &c, &d) || !(c & (1u << 27))) return false;  // OSXSAVE
    // XCR0: the OS saves SSE, AVX and all three AVX-512 state components (bits 1, 2, 5-7).
    unsigned lo = 0, hi = 0;
    __asm__ volatile("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
    const unsigned kAvx512State = (1u << 1) | (1u << 2) | (1u << 5) | (1u << 6) | (1u << 7);
    if ((lo & kAvx512State) != kAvx512State) return false;
    if (!__get_cpuid_count(7, 0, &a, &b, &c, &d)) return false;
    const bool amx_bf16 = d & (1u << 22);
    if (!__get_cpuid_count(7, 1, &a, &b, &c, &d)) return amx_bf16;
    const bool avx512_bf16 = a & (1u << 5);
    return avx512_bf16 || amx_bf16;
  }();
  return has;
#else
  return false;
#endif
}

bool HasOneDnn() { return at::hasMKLDNN(); }

Precision ResolvePrecision(const std::string& requested, const std::string& device) {
  CheckPrecisionName(requested, "precision");
  if (requested == "bf16") return Precision::kBFloat16;
  if (requested == "fp32") return Precision::kFloat32;
  return device == "cpu" && CpuHasNativeBf16() && HasOneDnn() ? Precision::kBFloat16
                                                              : Precision::kFloat32;
}

Json PrecisionJson(const std::string& requested, const std::string& device) {
  return {{"requested", requested},
          {"resolved", PrecisionName(ResolvePrecision(requested, device))},
          {"cpu_native_bf16", CpuHasNativeBf16()},
          {"onednn", HasOneDnn()}};
}

at::Tensor LinearIn(Precision precision, const at::Tensor& x, const torch::nn::Linear& layer) {
  const at::Tensor& bias = layer->bias;
  // What LinearImpl::forward computes (the float32 path is unchanged).
  if (precision == Precision::kFloat32) return at::linear(x, layer->weight, bias);
  return at::linear(x.to(at::kBFloat16), layer->weight.to(at::kBFloat16),
                    bias.defined() ? bias.to(at::kBFloat16) : at::Tensor());
}

}  // namespace wsnerf
