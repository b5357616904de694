#pragma once
// The radiance field: world position -> contraction -> hash-grid encoding (fused kernel) ->
// density MLP (sigma and geometry features) -> color MLP over [geometry features, spherical
// harmonics of the view direction] -> linear radiance in [0,1] (sigmoid). The design follows
// instant-ngp / nerfacc's ngp.py (notes/architectures.md 5), sized for CPUs.
//
// Gradients flow to all parameters and to the input positions and directions (the trainer
// optimizes camera poses through the rays).

#include "engine/field/contraction.h"
#include "engine/field/hash_encoding.h"
#include "engine/field/mixed_precision.h"

#include <ATen/ATen.h>
#include <torch/nn/module.h>
#include <torch/nn/modules/linear.h>

#include <string>
#include <vector>
#include "core/enum_names.h"

namespace wsnerf {

// Density activation: "trunc_exp" (exp, gradient clamped at 15, as instant-ngp) or "softplus".
enum class DensityActivation { kTruncExp, kSoftplus };
WSNERF_ENUM_NAMES(DensityActivation, {
    {DensityActivation::kTruncExp, "trunc_exp"}, {DensityActivation::kSoftplus, "softplus"}})
// UserError naming `context` for any other name.
DensityActivation ParseDensityActivation(const std::string& name,
                                         const std::string& context = "field.density_activation");
const char* DensityActivationName(DensityActivation activation);

struct FieldOptions {
  // Hash grid (tcnn semantics). CPU presets use a smaller table (log2 14-17).
  HashEncodingOptions encoding;
  // World -> unit cube mapping (recorded in the config).
  ContractionOptions contraction;
  // Geometry features passed from the density MLP to the color MLP (density MLP outputs
  // 1 + geo_features values).
  int geo_features = 15;
  // Density MLP: hidden width and number of hidden layers (ReLU).
  int density_hidden_width = 64;
  int density_hidden_layers = 1;
  // Color MLP: hidden width and number of hidden layers (ReLU), sigmoid output.
  int color_hidden_width = 64;
  int color_hidden_layers = 2;
  // Degree of the spherical harmonics of the view direction (4 = 16 coefficients), 1..5.
  int sh_degree = 4;
  DensityActivation density_activation = DensityActivation::kTruncExp;
  // Added to the raw density output before the activation (nerfacc ngp.py uses -1).
  double density_bias = -1.0;
  // Precision of the MLPs' matrix products: "auto" (bf16 where the CPU has native bf16 and
  // libtorch has oneDNN, else fp32), "bf16" or "fp32" (mixed_precision.h). The master weights,
  // the density and colour activations (exp, sigmoid) and all outputs stay float32; the hidden
  // layers' activations are bf16. Resolved when the field is built.
  std::string precision = "auto";

  void Check() const;
};

struct FieldOutput {
  at::Tensor sigma;  // [N] volume density (world units^-1), >= 0
  at::Tensor rgb;    // [N,3] linear radiance in [0,1]
};

class RadianceField : public torch::nn::Module {
 public:
  explicit RadianceField(const FieldOptions& options);

  // positions [N,3] world, directions [N,3] (any length; normalized here).
  FieldOutput Query(const at::Tensor& positions, const at::Tensor& directions);
  // Packed form used by the renderer: one direction per ray, sample i belongs to ray
  // ray_indices[i] (int64 [M]). The SH encoding runs per ray, then is gathered per sample.
  FieldOutput QueryPacked(const at::Tensor& positions, const at::Tensor& ray_directions,
                          const at::Tensor& ray_indices);
  // QueryPacked in two halves, for a render that decides which samples to keep from their density
  // and then shades only those, without running the trunk twice: world positions [M,3] -> the
  // trunk's raw output [M, 1 + geo_features]; then rows of it (any subset, in sample order) ->
  // sigma and rgb. ShadeTrunkPacked(QueryTrunk(p), d, i) is exactly QueryPacked(p, d, i).
  at::Tensor QueryTrunk(const at::Tensor& positions);
  FieldOutput ShadeTrunkPacked(const at::Tensor& trunk, const at::Tensor& ray_directions,
                               const at::Tensor& ray_indices);
  // sigma of the trunk's raw output [M, 1 + geo_features] -> [M].
  at::Tensor TrunkDensity(const at::Tensor& trunk) const { return Activate(trunk.select(1, 0)); }
  // Density only (occupancy-grid updates). positions [N,3] world -> [N].
  at::Tensor QueryDensity(const at::Tensor& positions);
  // Same from unit-cube coordinates (no contraction; the occupancy grid evaluates cells).
  at::Tensor QueryDensityUnit(const at::Tensor& unit_positions);

  // Parameter groups: the hash table(s), and all MLP weights and biases. The trainer gives them
  // different learning rates. Together they are exactly parameters().
  std::vector<at::Tensor> GridParameters() const;
  std::vector<at::Tensor> MlpParameters() const;

  const FieldOptions& options() const { return options_; }
  // What options().precision resolved to on this machine (recorded in results).
  Precision precision() const { return precision_; }
  const HashGridLayout& layout() const { return layout_; }

 private:
  // Shared trunk: unit positions -> raw density MLP output [N, 1 + geo_features].
  at::Tensor DensityTrunk(const at::Tensor& unit_positions);
  at::Tensor Activate(const at::Tensor& raw_density) const;
  at::Tensor ColorHead(const at::Tensor& trunk_out, const at::Tensor& sh);
  // dtype of the MLPs' activations: float32, or bfloat16 on the mixed-precision path.
  at::ScalarType ComputeType() const;

  FieldOptions options_;
  Precision precision_ = Precision::kFloat32;
  HashGridLayout layout_;
  at::Tensor table_;  // registered as "hash_table"
  std::vector<torch::nn::Linear> density_layers_;
  std::vector<torch::nn::Linear> color_layers_;
};

}  // namespace wsnerf
