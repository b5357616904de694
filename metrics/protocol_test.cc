#include "metrics/protocol.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/safetensors.h"
#include "core/sha256.h"
#include "core/testing.h"
#include "metrics/lpips.h"
#include "metrics/metric_registry.h"
#include "metrics/niqe_bundled_model.h"
#include "metrics/psnr.h"
#include "metrics/ssim.h"

namespace wsnerf {
namespace {

Image MakeImage(const at::Tensor& t) {
  Image im;
  im.data = t.contiguous();
  return im;
}

TEST(Registry, EveryProtocolMetricIsRegistered) {
  for (const Protocol& p : Protocols()) {
    for (const std::string& m : p.metrics) {
      const MetricInfo& info = FindMetric(m);
      if (!p.needs_reference) {
        EXPECT_EQ(info.mode, MetricMode::kNoReference) << m;
      }
    }
  }
  EXPECT_THROW(FindMetric("ssim"), UserError);
  EXPECT_THROW(FindProtocol("bogus"), UserError);
  EXPECT_FALSE(HigherIsBetter("lpips_alex"));
  EXPECT_FALSE(HigherIsBetter("niqe"));
  EXPECT_TRUE(HigherIsBetter("ssim_deblurnerf"));
}

TEST(Protocol, BlurrfWithoutWeightsMarksLpipsAbsent) {
  MetricEvaluator ev("blurrf", MetricResources{});
  at::manual_seed(1);
  const Image gt = MakeImage(at::rand({40, 48, 3}));
  const Image pred = MakeImage((gt.data + 0.05 * at::randn({40, 48, 3})).clamp(0, 1));
  const ImageMetrics m = ev.Evaluate(pred, &gt);
  ASSERT_TRUE(m.at("psnr").has_value());
  EXPECT_FALSE(m.at("lpips_alex").has_value());
  EXPECT_TRUE(ev.IsAbsent("lpips_alex"));
  EXPECT_EQ(ev.WeightsJson()["lpips_alex"], "absent");
  EXPECT_EQ(ev.WeightsJson()["psnr"], "none");
  // blurrf compares the 8-bit PNG a render would be saved as.
  const at::Tensor q = QuantizeTo8Bit(pred.data);
  EXPECT_DOUBLE_EQ(*m.at("psnr"), Psnr(q, gt.data));
  EXPECT_DOUBLE_EQ(*m.at("ssim_deblurnerf"), Ssim(q, gt.data, SsimConvention::kDeblurNerf));
}

TEST(Protocol, SizeMismatchAndMissingReferenceAreUserErrors) {
  MetricEvaluator ev("nerfbaselines", MetricResources{});
  const Image a = MakeImage(at::rand({32, 32, 3}));
  const Image b = MakeImage(at::rand({32, 33, 3}));
  EXPECT_THROW(ev.Evaluate(a, &b), UserError);
  EXPECT_THROW(ev.Evaluate(a, nullptr), UserError);
}

TEST(Protocol, LpipsFromModelsDirIsUsedAndRecorded) {
  const std::string dir = testing::MakeTempDir("protocol_models");
  at::manual_seed(2);
  std::map<std::string, at::Tensor> t;
  for (const auto& [name, shape] : LpipsExpectedTensors(LpipsNet::kAlex)) {
    t[name] = at::randn(shape) * 0.05;
  }
  WriteSafetensors(dir + "/lpips_alex.safetensors", t);
  MetricResources r;
  r.models_dir = dir;
  MetricEvaluator ev("blurrf", r);
  const Image gt = MakeImage(at::rand({48, 48, 3}));
  const Image pred = MakeImage(at::rand({48, 48, 3}));
  const ImageMetrics m = ev.Evaluate(pred, &gt);
  ASSERT_TRUE(m.at("lpips_alex").has_value());
  const Lpips direct = Lpips::FromTensors(t, LpipsNet::kAlex, "t");
  EXPECT_NEAR(*m.at("lpips_alex"), direct.Distance(QuantizeTo8Bit(pred.data), gt.data), 1e-6);
  EXPECT_TRUE(ev.WeightsJson()["lpips_alex"].contains("sha256"));
  // An explicit path that does not exist is an error, not silently absent.
  r.lpips_alex_path = dir + "/missing.safetensors";
  EXPECT_THROW(MetricEvaluator("blurrf", r), UserError);
}

TEST(Protocol, RealNeedsNoReferenceAndSummaryAverages) {
  MetricResources r;
  r.niqe_model_path = testing::SharedData("niqe/modelparameters.mat");
  r.arniqa_path = std::string(WSNERF_SOURCE_DIR) + "/metrics/testdata/arniqa_fixture.onnx";
  MetricEvaluator ev("real", r);
  EvaluationSummary summary(ev);
  at::manual_seed(3);
  std::vector<double> niqe;
  for (int i = 0; i < 2; ++i) {
    const Image im = MakeImage(at::rand({100, 110, 3}));
    const ImageMetrics m = ev.Evaluate(im, nullptr);
    ASSERT_TRUE(m.at("niqe") && m.at("arniqa"));
    niqe.push_back(*m.at("niqe"));
    summary.Add("img" + std::to_string(i), m);
  }
  const Json j = summary.ToJson();
  EXPECT_EQ(j["protocol"], "real");
  EXPECT_EQ(j["count"], 2);
  EXPECT_NEAR(j["mean"]["niqe"].get<double>(), (niqe[0] + niqe[1]) / 2, 1e-12);
  EXPECT_TRUE(j["per_image"].contains("img1"));
  EXPECT_TRUE(j["weights"]["niqe"].contains("sha256"));
  EXPECT_TRUE(j["weights"]["arniqa"]["regressor"].contains("sha256"));
  EXPECT_NE(summary.Table().find("mean"), std::string::npos);
}

TEST(Protocol, AbsentMeanIsAbsentInJson) {
  MetricResources none;
  none.use_bundled_niqe = false;
  MetricEvaluator ev("real", none);
  EvaluationSummary summary(ev);
  summary.Add("a", ev.Evaluate(MakeImage(at::rand({100, 100, 3})), nullptr));
  const Json j = summary.ToJson();
  EXPECT_EQ(j["mean"]["niqe"], "absent");
  EXPECT_EQ(j["per_image"]["a"]["arniqa"], "absent");
  EXPECT_NE(summary.Table().find("absent"), std::string::npos);
}

// NIQE needs no learned weights: with no model named, the official one shipped in metrics/data/
// is used and recorded with its sha256; ARNIQA stays absent without its weights.
TEST(Protocol, NiqeUsesTheShippedOfficialModelWhenNoneIsNamed) {
  const auto shipped = BundledNiqeModelPath();
  ASSERT_TRUE(shipped.has_value()) << "metrics/data/niqe_modelparameters.mat is missing";
  EXPECT_EQ(Sha256File(*shipped), kBundledNiqeModelSha256);
  MetricEvaluator ev("real", MetricResources{});
  at::manual_seed(4);
  const Image im = MakeImage(at::rand({96, 128, 3}));  // the tiny preset's size: one block
  const ImageMetrics m = ev.Evaluate(im, nullptr);
  ASSERT_TRUE(m.at("niqe").has_value());
  EXPECT_TRUE(std::isfinite(*m.at("niqe")));
  EXPECT_FALSE(m.at("arniqa").has_value());
  const Json w = ev.WeightsJson();
  EXPECT_EQ(w["niqe"]["sha256"], kBundledNiqeModelSha256) << w;
  EXPECT_EQ(w["niqe"]["bundled"], true);
  EXPECT_EQ(w["arniqa"], "absent");
  // The same numbers as the reference copy named explicitly.
  MetricResources named;
  named.niqe_model_path = testing::SharedData("niqe/modelparameters.mat");
  MetricEvaluator explicit_ev("real", named);
  EXPECT_DOUBLE_EQ(*explicit_ev.Evaluate(im, nullptr).at("niqe"), *m.at("niqe"));
  EXPECT_FALSE(explicit_ev.WeightsJson()["niqe"].contains("bundled"));
  // An explicit model overrides the shipped one.
  const std::string dir = testing::MakeTempDir("protocol_niqe");
  NiqeModel other = ReadNiqeModel(*shipped);
  other.mu *= 1.5;
  WriteNiqeModelJson(dir + "/other.json", other, Json::object());
  named.niqe_model_path = dir + "/other.json";
  const double with_other = *MetricEvaluator("real", named).Evaluate(im, nullptr).at("niqe");
  EXPECT_GT(std::abs(with_other - *m.at("niqe")), 1e-3);
  // A relocated copy that is not the official model is refused, not used.
  WriteFileAtomic(dir + "/fake.mat", "not a model");
  setenv("WSNERF_NIQE_MODEL", (dir + "/fake.mat").c_str(), 1);
  EXPECT_THROW(MetricEvaluator("real", MetricResources{}), FileError);
  unsetenv("WSNERF_NIQE_MODEL");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace wsnerf
