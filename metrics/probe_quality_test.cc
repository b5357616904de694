#include "metrics/probe_quality.h"

#include <Eigen/Core>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <filesystem>

#include "core/error.h"
#include "core/image_io.h"
#include "core/testing.h"
#include "metrics/niqe.h"

namespace wsnerf {
namespace {

namespace fs = std::filesystem;

const std::string kTestData = std::string(WSNERF_SOURCE_DIR) + "/metrics/testdata/";

std::string OfficialModel() { return testing::SharedData("niqe/modelparameters.mat"); }

ProbeQualityOptions NiqeOptionsWith(const std::string& model, int block) {
  ProbeQualityOptions o;
  o.niqe_model = model;
  o.niqe_block_size = block;
  return o;
}

at::Tensor Calibration(const std::string& name) {
  return ReadImage(testing::SharedData("iqa_calibration/ref/" + name + ".bmp")).data;
}

// Four 192x128 views (the quick preset's size) cut from a 512x384 TID2013 reference image.
std::vector<at::Tensor> FourViews(const at::Tensor& image) {
  std::vector<at::Tensor> views;
  const std::vector<std::pair<int, int>> corners = {{0, 0}, {0, 320}, {256, 0}, {256, 320}};
  for (const auto& [y, x] : corners) {
    views.push_back(image.slice(0, y, y + 128).slice(1, x, x + 192).contiguous());
  }
  return views;
}

// Gaussian blur of an HxWx3 float image (sigma 0: unchanged), kernel radius ceil(3 sigma),
// reflect-101 border.
at::Tensor Blur(const at::Tensor& hwc, double sigma) {
  if (sigma == 0.0) return hwc;
  at::Tensor t = hwc.contiguous().clone();
  cv::Mat m(static_cast<int>(t.size(0)), static_cast<int>(t.size(1)), CV_32FC3,
            t.data_ptr<float>());
  const int k = 2 * static_cast<int>(std::ceil(3.0 * sigma)) + 1;
  cv::Mat out;
  cv::GaussianBlur(m, out, cv::Size(k, k), sigma, sigma);
  out.copyTo(m);
  return t;
}

std::vector<at::Tensor> BlurAll(const std::vector<at::Tensor>& views, double sigma) {
  std::vector<at::Tensor> out;
  for (const at::Tensor& v : views) out.push_back(Blur(v, sigma));
  return out;
}

TEST(ProbeQuality, ScoringTwiceIsBitIdentical) {
  const std::vector<at::Tensor> views = FourViews(Calibration("I04"));
  const ProbeQuality q(NiqeOptionsWith(OfficialModel(), 96));
  const double a = q.Score(views);
  const double b = q.Score(views);
  EXPECT_EQ(a, b);
  EXPECT_EQ(ProbeQuality(NiqeOptionsWith(OfficialModel(), 96)).Score(views), a);
  // Blocks are scored in parallel into their own rows: the thread count cannot change Q.
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  const double single_thread = q.Score(views);
  cv::setNumThreads(threads);
  EXPECT_EQ(single_thread, a);
  EXPECT_TRUE(std::isfinite(a));
  EXPECT_LT(a, 0.0);  // -distance
}

TEST(ProbeQuality, OneImageIsMinusItsNiqe) {
  // 192x128 holds two 96-blocks: the pooled covariance is the image's own.
  const at::Tensor view = FourViews(Calibration("I04"))[0];
  const NiqeModel model = ReadNiqeModel(OfficialModel());
  NiqeOptions options;
  options.block_size = 96;
  EXPECT_EQ(ProbeQuality(NiqeOptionsWith(OfficialModel(), 96)).Score({view}),
            -Niqe(view, model, options));
}

TEST(ProbeQuality, PoolingIsTheDistanceOfAllBlocksTogether) {
  // Independent computation: stack the feature rows, plain mean and sample covariance.
  const std::vector<at::Tensor> views = FourViews(Calibration("I06"));
  const NiqeModel model = ReadNiqeModel(OfficialModel());
  Eigen::MatrixXd rows(0, 36);
  for (const at::Tensor& v : views) {
    const Eigen::MatrixXd f = NiqeFeatures(NiqeGrayImage(v, NiqeGray::kMatlabRgb2Gray), 96);
    Eigen::MatrixXd grown(rows.rows() + f.rows(), 36);
    grown << rows, f;
    rows = grown;
  }
  ASSERT_EQ(rows.rows(), 8);
  ASSERT_TRUE(rows.allFinite());
  const Eigen::RowVectorXd mean = rows.colwise().mean();
  const Eigen::MatrixXd centred = rows.rowwise() - mean;
  const Eigen::MatrixXd cov = centred.transpose() * centred / 7.0;
  const Eigen::VectorXd d = model.mu - mean.transpose();
  const double expected = std::sqrt(d.dot(PseudoInverse((model.cov + cov) / 2.0) * d));
  const double pooled = -ProbeQuality(NiqeOptionsWith(OfficialModel(), 96)).Score(views);
  EXPECT_NEAR(pooled, expected, 1e-9 * expected);
  // Not the mean of the per-view scores (each view alone has a rank-1 covariance).
  NiqeOptions options;
  double mean_single = 0.0;
  for (const at::Tensor& v : views) mean_single += Niqe(v, model, options) / 4.0;
  EXPECT_GT(std::abs(mean_single - pooled), 1e-3 * pooled);
}

// niqe-fit at block 32 on three TID2013 reference images that are not the test's image (0.9 s;
// fitted once per test binary).
std::string FittedModel32() {
  static const std::string path = [] {
    const std::string dir = testing::MakeTempDir("probe_quality_fit");
    std::vector<std::string> paths;
    for (const char* name : {"I03", "I08", "I19"}) {
      paths.push_back(testing::SharedData(std::string("iqa_calibration/ref/") + name + ".bmp"));
    }
    NiqeFitOptions fit;
    fit.block_size = 32;
    const NiqeFitResult r = FitNiqeModel(paths, fit);
    const std::string file = dir + "/niqe_block32.json";
    WriteNiqeModelJson(file, r.model, Json{{"block_size", 32}, {"gray", "rgb2gray"}});
    return file;
  }();
  return path;
}

TEST(ProbeQuality, MonotoneUnderGaussianBlur) {
  const std::vector<at::Tensor> views = FourViews(Calibration("I04"));
  const std::vector<double> sigmas = {0.0, 0.5, 1.0, 2.0};
  const std::string fitted = FittedModel32();
  for (const auto& [model, block] :
       std::vector<std::pair<std::string, int>>{{OfficialModel(), 96}, {fitted, 32}}) {
    const ProbeQuality q(NiqeOptionsWith(model, block));
    std::vector<double> scores;
    for (double s : sigmas) scores.push_back(q.Score(BlurAll(views, s)));
    for (size_t i = 1; i < scores.size(); ++i) {
      // Measured Q at sigma 0, 0.5, 1, 2: official/96 -4.051 -4.327 -6.265 -8.798, fitted/32
      // -3.90 -4.99 -10.86 -30.11; the smallest step (0.28) is far above round-off (Q is
      // deterministic), so a failure means the scorer changed.
      EXPECT_LT(scores[i], scores[i - 1]) << "block " << block << " sigma " << sigmas[i];
    }
  }
}

TEST(ProbeQuality, OnnxScorerAppliesTheModelsOrientation) {
  // The fixture's score is a sharpness (higher is better); flipped in a copy whose JSON says
  // lower is better, Q must flip sign.
  const std::vector<at::Tensor> views = FourViews(Calibration("I04"));
  ProbeQualityOptions o;
  o.scorer = "onnx:" + kTestData + "onnx_nriqa_fixture.onnx";
  const ProbeQuality higher(o);
  const std::string dir = testing::MakeTempDir("probe_quality_onnx");
  fs::copy_file(kTestData + "onnx_nriqa_fixture.onnx", dir + "/m.onnx");
  Json c = ReadJsonFile(kTestData + "onnx_nriqa_fixture.json");
  c["higher_is_better"] = false;
  WriteJsonFile(dir + "/m.json", c);
  o.scorer = "onnx:" + dir + "/m.onnx";
  const ProbeQuality lower(o);
  const double sharp = higher.Score(views), blurred = higher.Score(BlurAll(views, 1.0));
  EXPECT_GT(sharp, blurred);
  EXPECT_EQ(lower.Score(views), -sharp);
  EXPECT_EQ(higher.Score(views), sharp);
  EXPECT_NE(lower.record()["orientation"].get<std::string>().find("-model"), std::string::npos);
}

TEST(ProbeQuality, RecordNamesModelBlockPoolingAndOrientation) {
  const Json r = ProbeQuality(NiqeOptionsWith(OfficialModel(), 96)).record();
  EXPECT_EQ(r["scorer"], "niqe");
  EXPECT_EQ(r["model"]["sha256"].get<std::string>().size(), 64u);
  EXPECT_EQ(r["block_size"], 96);
  EXPECT_EQ(r["model_block_size"], 96);
  EXPECT_TRUE(r.contains("pooling"));
  EXPECT_NE(r["orientation"].get<std::string>().find("-NIQE"), std::string::npos);
}

TEST(ProbeQuality, OptionAndModelMismatchesAreErrors) {
  ProbeQualityOptions o;
  o.scorer = "brisque";
  EXPECT_THROW(o.Check(), UserError);
  o.scorer = "onnx:";
  EXPECT_THROW(o.Check(), UserError);
  o = NiqeOptionsWith(OfficialModel(), 95);
  EXPECT_THROW(o.Check(), UserError);
  // The official model was fitted at 96; a niqe-fit JSON records its block size.
  EXPECT_THROW(ProbeQuality(NiqeOptionsWith(OfficialModel(), 48)), FileError);
  try {
    ProbeQuality(NiqeOptionsWith(FittedModel32(), 96));
    ADD_FAILURE() << "expected a block size mismatch";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("block size 32"), std::string::npos) << e.what();
  }
  EXPECT_EQ(ProbeQuality(NiqeOptionsWith(FittedModel32(), 32)).record()["model_block_size"], 32);
  // No model anywhere.
  ProbeQualityOptions none;
  none.models_dir = testing::MakeTempDir("probe_quality_empty");
  EXPECT_THROW(ProbeQuality{none}, UserError);
  none.scorer = "arniqa";
  EXPECT_THROW(ProbeQuality{none}, UserError);
  // A model named in the models folder is found.
  fs::copy_file(OfficialModel(), none.models_dir + "/niqe_modelparameters.mat");
  none.scorer = "niqe";
  EXPECT_EQ(ProbeQuality(none).record()["model_block_size"], 96);
  // Mixed sizes and too-small images.
  const ProbeQuality q(NiqeOptionsWith(OfficialModel(), 96));
  EXPECT_THROW(q.Score({}), UserError);
  EXPECT_THROW(q.Score({at::rand({128, 192, 3}), at::rand({128, 191, 3})}), UserError);
  EXPECT_THROW(q.Score({at::rand({64, 192, 3})}), UserError);
}

}  // namespace
}  // namespace wsnerf
