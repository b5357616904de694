#pragma once
// Mixed precision for the radiance field's MLPs (SPEC 10). On this machine kind (AMD EPYC with
// AVX-512 bf16) oneDNN, bundled with Debian's libtorch, runs bfloat16 matrix products of our
// shapes ~6x faster than OpenBLAS runs them in float32. The master weights, the optimizer state,
// the density/colour activations, the compositing and the loss stay float32: only the inputs of
// each linear layer are rounded to bfloat16 (as CPU autocast does), and the casts are ordinary
// autograd ops, so every parameter receives a float32 gradient.
//
// The requested precision is a name: "auto" (bf16 where the CPU has native bf16 dot products
// and libtorch has oneDNN, fp32 elsewhere), "bf16" or "fp32" (the float32 path, unchanged).

#include <ATen/ATen.h>
#include <torch/nn/modules/linear.h>

#include <string>

#include "core/enum_names.h"
#include "core/json_config.h"

namespace wsnerf {

enum class Precision { kFloat32, kBFloat16 };
WSNERF_ENUM_NAMES(Precision, {{Precision::kFloat32, "fp32"}, {Precision::kBFloat16, "bf16"}})

// "fp32" or "bf16".
std::string PrecisionName(Precision precision);
// Throws UserError naming `context` unless `requested` is "auto", "bf16" or "fp32".
void CheckPrecisionName(const std::string& requested, const std::string& context);

// The CPU executes bfloat16 dot products natively (AVX512_BF16 or AMX-BF16 per cpuid) and the OS
// saves the AVX-512 state. Without them oneDNN emulates bf16, slower than float32.
bool CpuHasNativeBf16();
// This libtorch was built with oneDNN (MKL-DNN), which runs its bf16 matrix products; without it
// they fall back to a slow reference GEMM.
bool HasOneDnn();
// "auto" -> kBFloat16 on a CPU device when CpuHasNativeBf16() and HasOneDnn(), else kFloat32;
// "bf16" / "fp32" as named (bf16 is honoured everywhere: correct, if slower, without support).
Precision ResolvePrecision(const std::string& requested, const std::string& device = "cpu");
// For results.json and `wsnerf version`: {"requested", "resolved", "cpu_native_bf16", "onednn"}.
Json PrecisionJson(const std::string& requested, const std::string& device = "cpu");

// x W^T + b of `layer` in `precision`. kBFloat16 rounds x (if float32), W and b to bfloat16 and
// returns bfloat16; kFloat32 is the layer's own forward (float32). x may already be bfloat16.
at::Tensor LinearIn(Precision precision, const at::Tensor& x, const torch::nn::Linear& layer);

}  // namespace wsnerf
