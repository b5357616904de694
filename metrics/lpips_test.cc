#include "metrics/lpips.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/safetensors.h"
#include "core/testing.h"

namespace wsnerf {
namespace {

std::map<std::string, at::Tensor> RandomTensors(LpipsNet net, uint64_t seed) {
  at::manual_seed(seed);
  std::map<std::string, at::Tensor> t;
  for (const auto& [name, shape] : LpipsExpectedTensors(net)) {
    t[name] = name.rfind("lin", 0) == 0 ? at::rand(shape) : at::randn(shape) * 0.05;
  }
  return t;
}

std::map<std::string, at::Tensor> ZeroTensors(LpipsNet net) {
  std::map<std::string, at::Tensor> t;
  for (const auto& [name, shape] : LpipsExpectedTensors(net)) t[name] = at::zeros(shape);
  return t;
}

std::vector<std::vector<float>> ReadLinCsv() {
  std::ifstream in(testing::SharedData("lpips/lpips_v0.1_alex_lin.csv"));
  std::vector<std::vector<float>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<float> row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) {
      try {
        row.push_back(std::stof(cell));
      } catch (const std::exception&) {  // a header or label cell
      }
    }
    if (!row.empty()) rows.push_back(row);
  }
  return rows;
}

// Two-channel first tap: channel 0 = relu(scaled red at the kernel centre), channel 1 = 1;
// every later tap is constant (zero weights, zero bias) and adds nothing.
double HandLpips(double p, double q, double w0, double w1) {
  auto scaled = [](double v) { return std::max(0.0, ((2 * v - 1) - (-0.030)) / 0.458); };
  const double a = scaled(p), b = scaled(q);
  const double na = std::sqrt(a * a + 1) + 1e-10, nb = std::sqrt(b * b + 1) + 1e-10;
  return w0 * std::pow(a / na - b / nb, 2) + w1 * std::pow(1 / na - 1 / nb, 2);
}

TEST(Lpips, HandComputableAlex) {
  auto t = ZeroTensors(LpipsNet::kAlex);
  t["net.slice1.0.weight"][0][0][5][5] = 1.0f;  // centre tap of red
  t["net.slice1.0.bias"][1] = 1.0f;             // constant channel
  t["lin0.model.1.weight"][0][0][0][0] = 0.7f;
  t["lin0.model.1.weight"][0][1][0][0] = 0.4f;
  const Lpips lpips = Lpips::FromTensors(t, LpipsNet::kAlex, "test");
  const double p = 0.8, q = 0.3;
  at::Tensor x = at::full({64, 64, 3}, 0.1, at::kFloat);
  at::Tensor y = x.clone();
  x.select(2, 0).fill_(p);
  y.select(2, 0).fill_(q);
  EXPECT_NEAR(lpips.Distance(x, y), HandLpips(p, q, 0.7, 0.4), 1e-6);
  EXPECT_NEAR(lpips.Distance(x, x), 0.0, 1e-12);
  // Only the first tap contributes.
  const auto layers = lpips.PerLayer(x.permute({2, 0, 1}).unsqueeze(0) * 2 - 1,
                                     y.permute({2, 0, 1}).unsqueeze(0) * 2 - 1);
  ASSERT_EQ(layers.size(), 5u);
  for (size_t k = 1; k < 5; ++k) EXPECT_EQ(layers[k].item<double>(), 0.0);
}

TEST(Lpips, HandComputableVgg) {
  auto t = ZeroTensors(LpipsNet::kVgg);
  t["net.slice1.0.weight"][0][0][1][1] = 1.0f;
  t["net.slice1.0.bias"][1] = 1.0f;
  t["net.slice1.2.weight"][0][0][1][1] = 1.0f;  // pass both channels through the second conv
  t["net.slice1.2.weight"][1][1][1][1] = 1.0f;
  t["lin0.model.1.weight"][0][0][0][0] = 0.25f;
  t["lin0.model.1.weight"][0][1][0][0] = 2.0f;
  const Lpips lpips = Lpips::FromTensors(t, LpipsNet::kVgg, "test");
  at::Tensor x = at::full({32, 40, 3}, 0.5, at::kFloat);
  at::Tensor y = x.clone();
  x.select(2, 0).fill_(0.9);
  y.select(2, 0).fill_(0.45);
  EXPECT_NEAR(lpips.Distance(x, y), HandLpips(0.9, 0.45, 0.25, 2.0), 1e-6);
}

TEST(Lpips, ScalingLayerAndNormalisation) {
  // A 1x1 identity trunk would be needed to see the scaling directly; instead check through the
  // first tap that the scaled value of each channel reaches the trunk with the v0.1 constants.
  auto t = ZeroTensors(LpipsNet::kAlex);
  for (int c = 0; c < 3; ++c) t["net.slice1.0.weight"][c][c][5][5] = 1.0f;
  const Lpips lpips = Lpips::FromTensors(t, LpipsNet::kAlex, "test");
  at::Tensor x = at::full({1, 3, 32, 32}, 0.25, at::kFloat);  // already in [-1,1]
  const auto taps = lpips.Features(x);
  ASSERT_EQ(taps.size(), 5u);
  for (int c = 0; c < 3; ++c) {
    const double expected = std::max(0.0, (0.25 - kLpipsShift[c]) / kLpipsScale[c]);
    EXPECT_NEAR(taps[0][0][c][3][3].item<double>(), expected, 1e-6) << c;
  }
}

TEST(Lpips, AlexTapShapes) {
  const Lpips lpips = Lpips::FromTensors(RandomTensors(LpipsNet::kAlex, 1), LpipsNet::kAlex, "t");
  const auto taps = lpips.Features(at::rand({1, 3, 384, 512}) * 2 - 1);
  const std::vector<std::vector<int64_t>> expected = {
      {1, 64, 95, 127}, {1, 192, 47, 63}, {1, 384, 23, 31}, {1, 256, 23, 31}, {1, 256, 23, 31}};
  for (size_t k = 0; k < 5; ++k) EXPECT_EQ(taps[k].sizes(), at::IntArrayRef(expected[k])) << k;
}

TEST(Lpips, VggTapShapes) {
  const Lpips lpips = Lpips::FromTensors(RandomTensors(LpipsNet::kVgg, 2), LpipsNet::kVgg, "t");
  const auto taps = lpips.Features(at::rand({1, 3, 64, 48}) * 2 - 1);
  const std::vector<int64_t> channels = {64, 128, 256, 512, 512};
  for (size_t k = 0; k < 5; ++k) {
    EXPECT_EQ(taps[k].size(1), channels[k]);
    EXPECT_EQ(taps[k].size(2), 64 >> k);
    EXPECT_EQ(taps[k].size(3), 48 >> k);
  }
}

TEST(Lpips, OfficialLinWeightsLoadIntoTheRightLayers) {
  const auto rows = ReadLinCsv();
  ASSERT_EQ(rows.size(), 5u);
  auto t = RandomTensors(LpipsNet::kAlex, 7);
  const std::vector<int64_t> channels = LpipsTapChannels(LpipsNet::kAlex);
  for (size_t k = 0; k < 5; ++k) {
    ASSERT_EQ(static_cast<int64_t>(rows[k].size()), channels[k]) << "CSV row " << k;
    t["lin" + std::to_string(k) + ".model.1.weight"] =
        at::tensor(rows[k]).view({1, channels[k], 1, 1});
  }
  const std::string dir = testing::MakeTempDir("lpips_lin");
  WriteSafetensors(dir + "/lpips_alex.safetensors", t);
  const Lpips lpips = Lpips::FromFile(dir + "/lpips_alex.safetensors", LpipsNet::kAlex);
  const double sums[5] = {2.349532, 16.143027, 39.268439, 27.197178, 20.317177};
  for (int k = 0; k < 5; ++k) {
    EXPECT_NEAR(lpips.LinWeight(k).sum().item<double>(), sums[k], 1e-4) << k;
    EXPECT_TRUE(at::equal(lpips.LinWeight(k).view({-1}), at::tensor(rows[k]))) << k;
  }
  // The lin weights change the distance exactly as the per-layer sum says.
  const at::Tensor a = at::rand({1, 3, 64, 64}) * 2 - 1, b = at::rand({1, 3, 64, 64}) * 2 - 1;
  const auto layers = lpips.PerLayer(a, b);
  double sum = 0;
  for (const auto& l : layers) sum += l.item<double>();
  EXPECT_NEAR(lpips.Forward(a, b).item<double>(), sum, 1e-6);
  EXPECT_GT(sum, 0.0);
}

TEST(Lpips, MalformedWeightsAreErrors) {
  auto t = RandomTensors(LpipsNet::kAlex, 3);
  t.erase("lin2.model.1.weight");
  try {
    Lpips::FromTensors(t, LpipsNet::kAlex, "w.safetensors");
    FAIL() << "expected an error";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("lin2.model.1.weight"), std::string::npos) << e.what();
  }
  t = RandomTensors(LpipsNet::kAlex, 3);
  t["net.slice3.6.weight"] = at::zeros({384, 192, 5, 5});
  EXPECT_THROW(Lpips::FromTensors(t, LpipsNet::kAlex, "w"), UserError);
  t = RandomTensors(LpipsNet::kAlex, 3);
  t["scaling_layer.shift"] = at::zeros({1, 3, 1, 1});
  EXPECT_THROW(Lpips::FromTensors(t, LpipsNet::kAlex, "w"), UserError);
  EXPECT_THROW(Lpips::FromFile("/nonexistent/lpips_alex.safetensors", LpipsNet::kAlex), UserError);
  const Lpips ok = Lpips::FromTensors(RandomTensors(LpipsNet::kAlex, 3), LpipsNet::kAlex, "w");
  EXPECT_THROW(ok.Distance(at::rand({8, 8, 3}), at::rand({8, 8, 3})), UserError);
}

}  // namespace
}  // namespace wsnerf

namespace wsnerf {
namespace {

// tools/export_weights.py has its own safetensors writer: its output must load here.
TEST(ExportWeights, PythonWriterOutputLoads) {
  const SafetensorsFile f = ReadSafetensors(std::string(WSNERF_SOURCE_DIR) +
                                            "/metrics/testdata/python_writer.safetensors");
  const at::Tensor& lin = f.Get("lin0.model.1.weight", {1, 4, 1, 1});
  EXPECT_TRUE(at::equal(lin.view({-1}), at::arange(4, at::kFloat) / 8));
  const at::Tensor& bias = f.Get("net.slice1.0.bias", {2});
  EXPECT_EQ(bias.scalar_type(), at::kDouble);
  EXPECT_EQ(bias[1].item<double>(), -2.0);
  EXPECT_EQ(f.metadata.at("source"), "tools/export_weights.py write_safetensors");
}

}  // namespace
}  // namespace wsnerf
