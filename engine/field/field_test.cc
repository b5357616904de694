#include "engine/field/field.h"

#include <gtest/gtest.h>

#include <set>

#include "core/error.h"

namespace wsnerf {
namespace {

FieldOptions TinyField() {
  FieldOptions o;
  o.encoding.num_levels = 6;
  o.encoding.log2_table_size = 12;
  o.encoding.max_resolution = 128;
  o.density_hidden_width = 32;
  o.color_hidden_width = 32;
  o.color_hidden_layers = 1;
  return o;
}

TEST(RadianceField, OutputsAndRanges) {
  at::manual_seed(10);
  RadianceField field(TinyField());
  at::Tensor x = at::randn({100, 3});
  at::Tensor d = at::randn({100, 3});
  FieldOutput out = field.Query(x, d);
  ASSERT_EQ(out.sigma.sizes(), (std::vector<int64_t>{100}));
  ASSERT_EQ(out.rgb.sizes(), (std::vector<int64_t>{100, 3}));
  EXPECT_TRUE((out.sigma >= 0).all().item<bool>());
  EXPECT_TRUE(((out.rgb >= 0) & (out.rgb <= 1)).all().item<bool>());
  EXPECT_TRUE(at::allclose(field.QueryDensity(x), out.sigma));
}

TEST(RadianceField, PackedQueryMatchesPerSampleQuery) {
  at::manual_seed(11);
  RadianceField field(TinyField());
  at::Tensor ray_dirs = at::randn({5, 3});
  at::Tensor idx = at::tensor({0, 0, 1, 3, 3, 3, 4}, at::kLong);
  at::Tensor x = at::randn({7, 3});
  FieldOutput a = field.QueryPacked(x, ray_dirs, idx);
  FieldOutput b = field.Query(x, ray_dirs.index_select(0, idx) * 3.0);  // length is ignored
  EXPECT_TRUE(at::allclose(a.sigma, b.sigma));
  EXPECT_TRUE(at::allclose(a.rgb, b.rgb, 1e-5, 1e-6));
}

TEST(RadianceField, ParameterGroupsPartitionParameters) {
  RadianceField field(TinyField());
  std::set<const void*> all, groups;
  for (const auto& p : field.parameters()) all.insert(p.data_ptr());
  for (const auto& p : field.GridParameters()) groups.insert(p.data_ptr());
  const size_t grid = groups.size();
  for (const auto& p : field.MlpParameters()) groups.insert(p.data_ptr());
  EXPECT_EQ(grid, 1u);
  EXPECT_EQ(all, groups);
  EXPECT_EQ(field.parameters().size(), field.GridParameters().size() + field.MlpParameters().size());
}

TEST(RadianceField, GradientsReachPositionsDirectionsAndAllParameters) {
  at::manual_seed(12);
  RadianceField field(TinyField());
  at::Tensor x = (at::rand({64, 3}) - 0.5).requires_grad_(true);
  at::Tensor d = at::randn({64, 3}).requires_grad_(true);
  FieldOutput out = field.Query(x, d);
  (out.sigma.sum() + out.rgb.sum()).backward();
  EXPECT_GT(x.grad().abs().sum().item<double>(), 0);
  EXPECT_GT(d.grad().abs().sum().item<double>(), 0);
  for (const auto& p : field.parameters()) {
    ASSERT_TRUE(p.grad().defined());
    EXPECT_TRUE(at::isfinite(p.grad()).all().item<bool>());
  }
}

TEST(RadianceField, CheckRejectsBadOptions) {
  FieldOptions o = TinyField();
  o.sh_degree = 7;
  EXPECT_THROW(o.Check(), UserError);
  EXPECT_THROW(ParseDensityActivation("relu"), UserError);
  EXPECT_EQ(ParseDensityActivation(DensityActivationName(DensityActivation::kSoftplus)),
            DensityActivation::kSoftplus);
}

}  // namespace
}  // namespace wsnerf
