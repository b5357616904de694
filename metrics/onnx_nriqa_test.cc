#include "metrics/onnx_nriqa.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/testing.h"
#include "metrics/metric_registry.h"
#include "metrics/protocol.h"

namespace wsnerf {
namespace {

namespace fs = std::filesystem;

// The fixture graph (metrics/testdata/make_onnx_nriqa_fixture.py): output 0 "sharpness" = mean
// squared valid Laplacian of the channel mean, output 1 "channel_mean" = per-channel means.
const std::string kFixture =
    std::string(WSNERF_SOURCE_DIR) + "/metrics/testdata/onnx_nriqa_fixture.onnx";

Json BaseConfig() {
  return Json{{"format", "wsnerf-onnx-nriqa"}, {"name", "fixture"}, {"higher_is_better", true}};
}

// A copy of the fixture model in a fresh folder with `config` as m.onnx.json; returns the path.
std::string ModelWith(const std::string& test, const Json& config) {
  const std::string dir = testing::MakeTempDir("onnx_nriqa_" + test);
  const std::string onnx = dir + "/m.onnx";
  fs::copy_file(kFixture, onnx);
  WriteJsonFile(onnx + ".json", config);
  return onnx;
}

// A one-pixel 0/1 checkerboard, equal in the three channels: every valid Laplacian is +-4.
at::Tensor Checkerboard(int h, int w) {
  at::Tensor y = at::arange(h).view({h, 1});
  at::Tensor x = at::arange(w).view({1, w});
  return ((y + x) % 2).to(at::kFloat).unsqueeze(2).repeat({1, 1, 3});
}

at::Tensor Constant(int h, int w, float r, float g, float b) {
  return at::tensor({r, g, b}).view({1, 1, 3}).repeat({h, w, 1});
}

// Expects a FileError whose message names `path` and contains `field`.
template <typename F>
void ExpectFileError(F&& f, const std::string& path, const std::string& field) {
  try {
    f();
    ADD_FAILURE() << "expected a FileError naming " << field;
  } catch (const FileError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find(field), std::string::npos) << what;
  }
}

TEST(OnnxGraphInfo, ReadsInputsAndOutputsInFileOrder) {
  const OnnxGraphInfo info = ReadOnnxGraphInfo(kFixture);
  EXPECT_EQ(info.inputs, std::vector<std::string>({"image"}));  // lap_w is an initializer
  // OpenCV lists its unconnected outputs as channel_mean, sharpness; the file order is this one.
  EXPECT_EQ(info.outputs, std::vector<std::string>({"sharpness", "channel_mean"}));
}

TEST(OnnxGraphInfo, TruncatedOrGarbageBytesNeverCrash) {
  const std::string bytes = ReadFileToString(kFixture);
  int errors = 0;
  for (size_t n = 0; n < bytes.size(); ++n) {
    try {
      ParseOnnxGraphInfo(bytes.substr(0, n), "prefix");
    } catch (const FileError&) {
      ++errors;
    }
  }
  // Only prefixes that end on a top-level field boundary after the graph (before the opset) parse.
  EXPECT_GE(errors, static_cast<int>(bytes.size()) - 2);
  EXPECT_THROW(ParseOnnxGraphInfo(std::string("\x3a\xff\xff\xff\xff\x0f", 6), "g"), FileError);
  EXPECT_THROW(ParseOnnxGraphInfo(std::string("\x0b\x01", 2), "group"), FileError);
}

TEST(OnnxNriqa, FixtureGivesHandCheckedSharpness) {
  // The committed config is <stem>.json beside the committed model.
  const OnnxNriqa m = OnnxNriqa::FromFile(kFixture);
  EXPECT_EQ(m.config().name, "laplacian_energy");
  EXPECT_EQ(m.output_name(), "sharpness");
  EXPECT_NEAR(m.Score(Checkerboard(10, 12)), 16.0, 1e-4);  // (4)^2, float conv round-off ~1e-6
  EXPECT_NEAR(m.Score(Constant(9, 9, 0.3f, 0.6f, 0.1f)), 0.0, 1e-10);
  EXPECT_DOUBLE_EQ(m.Quality(Checkerboard(10, 12)), m.Score(Checkerboard(10, 12)));
}

TEST(OnnxNriqa, ScaleMeanStdAndColourOrderAreApplied) {
  Json c = BaseConfig();
  c["scale"] = 255.0;
  c["mean"] = {10.0, 20.0, 30.0};
  c["std"] = {2.0, 4.0, 8.0};
  c["output_name"] = "channel_mean";
  c["reduction"] = "first";
  const at::Tensor im = Constant(6, 7, 0.2f, 0.5f, 0.8f);
  // RGB: the first input channel is R: (0.2 * 255 - 10) / 2 = 20.5.
  EXPECT_NEAR(OnnxNriqa::FromFile(ModelWith("rgb", c)).Score(im), 20.5, 1e-4);
  // BGR: the first input channel is B, normalised with mean[0], std[0]: (204 - 10) / 2 = 97.
  c["color_order"] = "BGR";
  EXPECT_NEAR(OnnxNriqa::FromFile(ModelWith("bgr", c)).Score(im), 97.0, 1e-4);
  // RGB channel values 20.5, (127.5 - 20) / 4 = 26.875, (204 - 30) / 8 = 21.75.
  c["color_order"] = "RGB";
  const std::map<std::string, double> expected = {
      {"mean", (20.5 + 26.875 + 21.75) / 3}, {"sum", 69.125}, {"min", 20.5}, {"max", 26.875}};
  for (const auto& [reduction, value] : expected) {
    c["reduction"] = reduction;
    EXPECT_NEAR(OnnxNriqa::FromFile(ModelWith("red_" + reduction, c)).Score(im), value, 1e-4)
        << reduction;
  }
  // The Laplacian ignores the mean and scales with scale / std: 16 * (255 / 2)^2.
  Json s = BaseConfig();
  s["scale"] = 255.0;
  s["mean"] = {5.0, 5.0, 5.0};
  s["std"] = {2.0, 2.0, 2.0};
  const OnnxNriqa m = OnnxNriqa::FromFile(ModelWith("sharp_scaled", s));
  EXPECT_NEAR(m.Score(Checkerboard(8, 8)) / (16.0 * 127.5 * 127.5), 1.0, 1e-6);
}

TEST(OnnxNriqa, OrientationIsApplied) {
  Json c = BaseConfig();
  c["higher_is_better"] = false;
  const std::string path = ModelWith("lower", c);
  const OnnxNriqa m = OnnxNriqa::FromFile(path);
  const at::Tensor im = Checkerboard(10, 10);
  EXPECT_NEAR(m.Score(im), 16.0, 1e-4);
  EXPECT_EQ(m.Quality(im), -m.Score(im));
  EXPECT_FALSE(HigherIsBetter("onnx:" + path));
  EXPECT_TRUE(HigherIsBetter("onnx:" + kFixture));
  EXPECT_EQ(m.Record()["higher_is_better"], false);
}

TEST(OnnxNriqa, FixedInputSizeResizesOrCrops) {
  Json c = BaseConfig();
  c["input_size"] = {8, 8};
  c["resize"] = "center_crop";
  c["output_name"] = "channel_mean";
  c["reduction"] = "first";
  // 12x16 image: zero border, ones in the central 8x8 (rows 2..9, cols 4..11).
  at::Tensor im = at::zeros({12, 16, 3});
  im.slice(0, 2, 10).slice(1, 4, 12).fill_(1.0f);
  const OnnxNriqa crop = OnnxNriqa::FromFile(ModelWith("crop", c));
  EXPECT_EQ(crop.Preprocess(im).sizes(), at::IntArrayRef({1, 3, 8, 8}));
  EXPECT_NEAR(crop.Score(im), 1.0, 1e-6);
  EXPECT_THROW(crop.Score(at::zeros({6, 16, 3})), UserError);  // smaller than the crop
  // area: 2x2 constant blocks in a checkerboard become a one-pixel checkerboard.
  Json a = BaseConfig();
  a["input_size"] = {8, 8};
  a["resize"] = "area";
  const at::Tensor blocks =
      Checkerboard(8, 8).repeat_interleave(2, 0).repeat_interleave(2, 1).contiguous();
  EXPECT_NEAR(OnnxNriqa::FromFile(ModelWith("area", a)).Score(blocks), 16.0, 1e-4);
  // none: the image must have the size.
  a["resize"] = "none";
  const OnnxNriqa none = OnnxNriqa::FromFile(ModelWith("none", a));
  EXPECT_NEAR(none.Score(Checkerboard(8, 8)), 16.0, 1e-4);
  EXPECT_THROW(none.Score(Checkerboard(9, 8)), UserError);
  EXPECT_EQ(none.Record()["input_size"], Json({8, 8}));
}

TEST(OnnxNriqa, ConfigBesideTheFileWinsOverTheStemJson) {
  const std::string dir = testing::MakeTempDir("onnx_nriqa_lookup");
  const std::string onnx = dir + "/m.onnx";
  fs::copy_file(kFixture, onnx);
  try {
    OnnxNriqa::FromFile(onnx);
    ADD_FAILURE() << "expected a FileError";
  } catch (const FileError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(onnx + ".json"), std::string::npos) << what;
    EXPECT_NE(what.find(dir + "/m.json"), std::string::npos) << what;
  }
  Json stem = BaseConfig();
  stem["name"] = "stem";
  WriteJsonFile(dir + "/m.json", stem);
  EXPECT_EQ(OnnxNriqa::FromFile(onnx).config().name, "stem");
  Json beside = BaseConfig();
  beside["name"] = "beside";
  WriteJsonFile(onnx + ".json", beside);
  EXPECT_EQ(OnnxNriqa::FromFile(onnx).config().name, "beside");
  EXPECT_THROW(OnnxNriqa::FromFile(dir + "/missing.onnx"), FileError);
}

TEST(OnnxNriqa, BadConfigErrorsNameTheFileAndTheField) {
  struct Case {
    const char* field;
    Json patch;
  };
  const std::vector<Case> cases = {
      {"format", {{"format", "wsnerf-arniqa-regressor"}}},
      {"higher_is_better", {{"higher_is_better", nullptr}}},  // null: removed below
      {"higher_is_better", {{"higher_is_better", 1}}},
      {"name", {{"name", "has space"}}},
      {"input_size", {{"input_size", {0, 5}}}},
      {"input_size", {{"input_size", "big"}}},
      {"resize", {{"resize", "nearest"}}},
      {"resize", {{"resize", "bilinear"}}},  // with input_size "any"
      {"color_order", {{"color_order", "rgb"}}},
      {"scale", {{"scale", -1.0}}},
      {"mean", {{"mean", {0.5, 0.5}}}},
      {"std", {{"std", {1.0, 0.0, 1.0}}}},
      {"reduction", {{"reduction", "median"}}},
      {"output_index", {{"output_index", -1}}},
      {"bogus_key", {{"bogus_key", 3}}},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    Json c = BaseConfig();
    for (const auto& [k, v] : cases[i].patch.items()) {
      if (v.is_null()) {
        c.erase(k);
      } else {
        c[k] = v;
      }
    }
    const std::string path = ModelWith("bad" + std::to_string(i), c);
    ExpectFileError([&] { OnnxNriqa::FromFile(path); }, path + ".json", cases[i].field);
  }
  // Fields checked against the graph: output_index out of range, an unknown output name, and a
  // 'single' reduction of a 3-value output (found at the first score).
  Json c = BaseConfig();
  c["output_index"] = 2;
  std::string path = ModelWith("out_range", c);
  ExpectFileError([&] { OnnxNriqa::FromFile(path); }, path + ".json", "output_index");
  c = BaseConfig();
  c["output_name"] = "nope";
  path = ModelWith("out_name", c);
  ExpectFileError([&] { OnnxNriqa::FromFile(path); }, path + ".json", "output_name");
  c = BaseConfig();
  c["output_index"] = 1;
  path = ModelWith("single", c);
  const OnnxNriqa m = OnnxNriqa::FromFile(path);
  ExpectFileError([&] { m.Score(Checkerboard(8, 8)); }, path + ".json", "reduction");
  // A file that is not ONNX.
  const std::string dir = testing::MakeTempDir("onnx_nriqa_junk");
  WriteJsonFile(dir + "/junk.onnx", Json{{"not", "onnx"}});
  WriteJsonFile(dir + "/junk.json", BaseConfig());
  EXPECT_THROW(OnnxNriqa::FromFile(dir + "/junk.onnx"), FileError);
}

TEST(OnnxMetric, EvaluatorRunsItAndRecordsBothFiles) {
  const std::string name = "onnx:" + kFixture;
  EXPECT_TRUE(IsOnnxMetricName(name));
  EXPECT_EQ(OnnxMetricPath(name), kFixture);
  EXPECT_THROW(OnnxMetricPath("onnx:"), UserError);
  const MetricInfo info = DescribeMetric(name);
  EXPECT_EQ(info.display, "laplacian_energy");
  EXPECT_EQ(info.mode, MetricMode::kNoReference);
  EXPECT_THROW(DescribeMetric("onnx:/nonexistent/model.onnx"), FileError);

  EXPECT_FALSE(CustomProtocol({name}).needs_reference);
  EXPECT_TRUE(CustomProtocol({"psnr", name}).needs_reference);
  EXPECT_THROW(CustomProtocol({name, name}), UserError);
  EXPECT_THROW(CustomProtocol({"ssim"}), UserError);

  MetricEvaluator ev(CustomProtocol({name}), MetricResources{});
  EXPECT_FALSE(ev.IsAbsent(name));
  Image im;
  im.data = Checkerboard(12, 12);
  const ImageMetrics m = ev.Evaluate(im, nullptr);
  ASSERT_TRUE(m.at(name).has_value());
  EXPECT_NEAR(*m.at(name), 16.0, 1e-4);
  const Json w = ev.WeightsJson()[name];
  EXPECT_EQ(w["onnx"]["sha256"].get<std::string>().size(), 64u);
  EXPECT_EQ(w["config"]["sha256"].get<std::string>().size(), 64u);
  EXPECT_EQ(w["output"], "sharpness");
  EvaluationSummary summary(ev);
  summary.Add("a", m);
  EXPECT_NE(summary.Table().find(name + " ^"), std::string::npos);
}

}  // namespace
}  // namespace wsnerf
