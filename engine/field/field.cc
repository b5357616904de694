#include "engine/field/field.h"

#include "core/error.h"
#include "engine/field/sh_encoding.h"

#include <torch/csrc/autograd/custom_function.h>

namespace wsnerf {
namespace {

// exp with the gradient's exponent clamped at 15 (instant-ngp / nerfacc trunc_exp): keeps
// early-training gradients finite without changing the forward value.
class TruncExpFunction : public torch::autograd::Function<TruncExpFunction> {
 public:
  static at::Tensor forward(torch::autograd::AutogradContext* ctx, const at::Tensor& x) {
    ctx->save_for_backward({x});
    return at::exp(x);
  }
  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const at::Tensor x = ctx->get_saved_variables()[0];
    return {grads[0] * at::exp(at::clamp_max(x, 15.0))};
  }
};

}  // namespace

DensityActivation ParseDensityActivation(const std::string& name, const std::string& context) {
  return ParseEnum<DensityActivation>(name, context);
}

const char* DensityActivationName(DensityActivation activation) {
  return EnumName(activation);
}

void FieldOptions::Check() const {
  encoding.Check();
  contraction.Check();
  WSNERF_USER_CHECK(geo_features >= 0 && geo_features <= 256,
                    "field.geo_features must be in [0, 256], got ", geo_features);
  WSNERF_USER_CHECK(density_hidden_width >= 1 && density_hidden_width <= 1024,
                    "field.density_hidden_width must be in [1, 1024], got ",
                    density_hidden_width);
  WSNERF_USER_CHECK(color_hidden_width >= 1 && color_hidden_width <= 1024,
                    "field.color_hidden_width must be in [1, 1024], got ", color_hidden_width);
  WSNERF_USER_CHECK(density_hidden_layers >= 0 && density_hidden_layers <= 8,
                    "field.density_hidden_layers must be in [0, 8], got ",
                    density_hidden_layers);
  WSNERF_USER_CHECK(color_hidden_layers >= 0 && color_hidden_layers <= 8,
                    "field.color_hidden_layers must be in [0, 8], got ", color_hidden_layers);
  WSNERF_USER_CHECK(sh_degree >= 1 && sh_degree <= 4, "field.sh_degree must be in [1, 4], got ",
                    sh_degree);
  WSNERF_USER_CHECK(std::isfinite(density_bias), "field.density_bias must be finite");
  CheckPrecisionName(precision, "trainer.precision");
}

RadianceField::RadianceField(const FieldOptions& options) : options_(options) {
  options_.Check();
  precision_ = ResolvePrecision(options_.precision);
  layout_ = MakeHashGridLayout(options_.encoding);
  table_ = register_parameter("hash_table", InitHashTable(layout_, options_.encoding.init_scale));
  int64_t in = options_.encoding.OutputDim();
  for (int i = 0; i < options_.density_hidden_layers; ++i) {
    density_layers_.push_back(register_module(
        "density_" + std::to_string(i), torch::nn::Linear(in, options_.density_hidden_width)));
    in = options_.density_hidden_width;
  }
  density_layers_.push_back(
      register_module("density_" + std::to_string(options_.density_hidden_layers),
                      torch::nn::Linear(in, 1 + options_.geo_features)));
  in = options_.geo_features + options_.sh_degree * options_.sh_degree;
  for (int i = 0; i < options_.color_hidden_layers; ++i) {
    color_layers_.push_back(register_module(
        "color_" + std::to_string(i), torch::nn::Linear(in, options_.color_hidden_width)));
    in = options_.color_hidden_width;
  }
  color_layers_.push_back(register_module(
      "color_" + std::to_string(options_.color_hidden_layers), torch::nn::Linear(in, 3)));
}

at::Tensor RadianceField::DensityTrunk(const at::Tensor& unit_positions) {
  at::Tensor h = HashEncode(unit_positions, table_, layout_);
  for (size_t i = 0; i + 1 < density_layers_.size(); ++i) {
    h = at::relu(LinearIn(precision_, h, density_layers_[i]));
  }
  return LinearIn(precision_, h, density_layers_.back());
}

at::Tensor RadianceField::Activate(const at::Tensor& raw) const {
  // Float32 from here on (a no-op on the float32 path): exp amplifies rounding errors.
  at::Tensor x = raw.to(at::kFloat) + options_.density_bias;
  if (options_.density_activation == DensityActivation::kSoftplus) return at::softplus(x);
  return TruncExpFunction::apply(x);
}

at::Tensor RadianceField::ColorHead(const at::Tensor& trunk_out, const at::Tensor& sh) {
  // sh arrives in the trunk's dtype (bf16 on the mixed-precision path).
  at::Tensor h = options_.geo_features > 0 ? at::cat({trunk_out.slice(1, 1), sh}, 1) : sh;
  for (size_t i = 0; i + 1 < color_layers_.size(); ++i) {
    h = at::relu(LinearIn(precision_, h, color_layers_[i]));
  }
  return at::sigmoid(LinearIn(precision_, h, color_layers_.back()).to(at::kFloat));
}

at::ScalarType RadianceField::ComputeType() const {
  return precision_ == Precision::kBFloat16 ? at::kBFloat16 : at::kFloat;
}

FieldOutput RadianceField::Query(const at::Tensor& positions, const at::Tensor& directions) {
  WSNERF_CHECK(positions.dim() == 2 && positions.size(1) == 3, "positions must be [N,3]");
  WSNERF_CHECK(directions.sizes() == positions.sizes(), "directions must be [N,3]");
  at::Tensor trunk = DensityTrunk(Contract(positions, options_.contraction));
  at::Tensor unit_dirs = directions / directions.norm(2, 1, true).clamp_min(1e-12);
  FieldOutput out;
  out.sigma = Activate(trunk.select(1, 0));
  out.rgb = ColorHead(trunk, SphericalHarmonics(unit_dirs, options_.sh_degree).to(ComputeType()));
  return out;
}

FieldOutput RadianceField::QueryPacked(const at::Tensor& positions,
                                       const at::Tensor& ray_directions,
                                       const at::Tensor& ray_indices) {
  WSNERF_CHECK(positions.dim() == 2 && positions.size(1) == 3, "positions must be [M,3]");
  WSNERF_CHECK(ray_indices.dim() == 1 && ray_indices.size(0) == positions.size(0),
               "ray_indices must be [M]");
  return ShadeTrunkPacked(QueryTrunk(positions), ray_directions, ray_indices);
}

at::Tensor RadianceField::QueryTrunk(const at::Tensor& positions) {
  WSNERF_CHECK(positions.dim() == 2 && positions.size(1) == 3, "positions must be [M,3]");
  return DensityTrunk(Contract(positions, options_.contraction));
}

FieldOutput RadianceField::ShadeTrunkPacked(const at::Tensor& trunk,
                                            const at::Tensor& ray_directions,
                                            const at::Tensor& ray_indices) {
  WSNERF_CHECK(ray_directions.dim() == 2 && ray_directions.size(1) == 3,
               "ray_directions must be [R,3]");
  WSNERF_CHECK(ray_indices.dim() == 1 && ray_indices.size(0) == trunk.size(0),
               "ray_indices must be [M]");
  at::Tensor unit_dirs = ray_directions / ray_directions.norm(2, 1, true).clamp_min(1e-12);
  // Cast per ray, then gather per sample (half the bytes on the bf16 path).
  at::Tensor sh = SphericalHarmonics(unit_dirs, options_.sh_degree)
                      .to(ComputeType())
                      .index_select(0, ray_indices);
  FieldOutput out;
  out.sigma = TrunkDensity(trunk);
  out.rgb = ColorHead(trunk, sh);
  return out;
}

at::Tensor RadianceField::QueryDensity(const at::Tensor& positions) {
  return QueryDensityUnit(Contract(positions, options_.contraction));
}

at::Tensor RadianceField::QueryDensityUnit(const at::Tensor& unit_positions) {
  WSNERF_CHECK(unit_positions.dim() == 2 && unit_positions.size(1) == 3,
               "positions must be [N,3]");
  return Activate(DensityTrunk(unit_positions).select(1, 0));
}

std::vector<at::Tensor> RadianceField::GridParameters() const { return {table_}; }

std::vector<at::Tensor> RadianceField::MlpParameters() const {
  std::vector<at::Tensor> out;
  for (const auto& layers : {&density_layers_, &color_layers_}) {
    for (const auto& layer : *layers) {
      for (const auto& p : layer->parameters()) out.push_back(p);
    }
  }
  return out;
}

}  // namespace wsnerf
