#include "metrics/probe_quality.h"

#include <Eigen/Core>

#include <cmath>
#include <filesystem>
#include <optional>

#include "core/error.h"
#include "core/image_io.h"
#include "core/weights.h"
#include "metrics/arniqa.h"
#include "metrics/niqe.h"
#include "metrics/onnx_nriqa.h"

namespace wsnerf {

namespace {

constexpr char kOfficialNiqeFile[] = "niqe_modelparameters.mat";
constexpr char kArniqaFile[] = "arniqa_koniq.onnx";
constexpr int kOfficialNiqeBlock = 96;

}  // namespace

void ProbeQualityOptions::Check() const {
  WSNERF_USER_CHECK(scorer == "niqe" || scorer == "arniqa" || IsOnnxMetricName(scorer),
                    "probe quality: scorer must be niqe, arniqa or onnx:FILE, got '", scorer, "'");
  if (IsOnnxMetricName(scorer)) OnnxMetricPath(scorer);  // a non-empty FILE
  WSNERF_USER_CHECK(niqe_block_size >= 8 && niqe_block_size % 2 == 0,
                    "probe quality: niqe_block_size must be even and at least 8, got ",
                    niqe_block_size);
}

struct ProbeQuality::Impl {
  std::string scorer;
  std::optional<NiqeModel> niqe;
  NiqeGray niqe_gray = NiqeGray::kMatlabRgb2Gray;
  int block_size = kOfficialNiqeBlock;
  std::optional<Arniqa> arniqa;
  std::optional<OnnxNriqa> onnx;
  Json record;
};

ProbeQuality::ProbeQuality(const ProbeQualityOptions& options) {
  options.Check();
  auto impl = std::make_shared<Impl>();
  impl->scorer = options.scorer;
  Json& rec = impl->record;
  rec["scorer"] = options.scorer;
  if (options.scorer == "niqe") {
    std::string path = options.niqe_model;
    if (path.empty()) {
      const auto found = FindWeightFile(options.models_dir, kOfficialNiqeFile);
      WSNERF_USER_CHECK(found.has_value(), "probe quality: no NIQE model: put ", kOfficialNiqeFile,
                        " in the models folder (",
                        options.models_dir.empty() ? "unset" : options.models_dir,
                        ") or name a niqe-fit model");
      path = *found;
    }
    WSNERF_FILE_CHECK(std::filesystem::is_regular_file(path), path, "NIQE model not found");
    impl->niqe = ReadNiqeModel(path);
    // The block size the model was fitted at: 96 for the official release, recorded by niqe-fit.
    Json model_block = "unknown";
    std::string gray = "rgb2gray";
    if (FileExtension(path) == "mat") {
      model_block = kOfficialNiqeBlock;
    } else {
      const Json info = ReadJsonFile(path).value("info", Json::object());
      if (info.contains("block_size")) {
        WSNERF_FILE_CHECK(info["block_size"].is_number_integer(), path,
                          "info.block_size must be an integer");
        model_block = info["block_size"];
      }
      if (info.contains("gray")) {
        WSNERF_FILE_CHECK(info["gray"].is_string(), path, "info.gray must be a string");
        gray = info["gray"].get<std::string>();
      }
    }
    WSNERF_FILE_CHECK(!model_block.is_number() || model_block.get<int>() == options.niqe_block_size,
                      path, "the NIQE model was fitted at block size ", model_block.dump(),
                      " but niqe_block_size is ", options.niqe_block_size,
                      " (fit one at that size: wsnerf niqe-fit --block-size ",
                      options.niqe_block_size, ")");
    impl->niqe_gray = ParseNiqeGray(gray);
    impl->block_size = options.niqe_block_size;
    rec["model"] = WeightsRecord(path);
    rec["block_size"] = options.niqe_block_size;
    rec["model_block_size"] = model_block;
    rec["gray"] = gray;
    rec["pooling"] = "features of every block of every image pooled into one mean/covariance";
    rec["orientation"] = "Q = -NIQE distance (higher is better)";
  } else if (options.scorer == "arniqa") {
    const auto found = FindWeightFile(options.models_dir, kArniqaFile);
    WSNERF_USER_CHECK(found.has_value(), "probe quality: ARNIQA needs ", kArniqaFile,
                      " (and its .regressor.json) in the models folder (",
                      options.models_dir.empty() ? "unset" : options.models_dir, ")");
    impl->arniqa = Arniqa::FromFiles(*found, ArniqaRegressorPathFor(*found));
    rec["model"] = impl->arniqa->Record();
    rec["pooling"] = "mean of the per-image scores";
    rec["orientation"] = "Q = ARNIQA score (higher is better)";
  } else {
    impl->onnx = OnnxNriqa::FromFile(OnnxMetricPath(options.scorer));
    rec["model"] = impl->onnx->Record();
    rec["pooling"] = "mean of the per-image oriented scores";
    rec["orientation"] = impl->onnx->config().higher_is_better
                             ? "Q = model score (the model's higher is better)"
                             : "Q = -model score (the model's lower is better)";
  }
  impl_ = std::move(impl);
}

double ProbeQuality::Score(const std::vector<at::Tensor>& images) const {
  WSNERF_USER_CHECK(!images.empty(), "probe quality: no probe images");
  for (const at::Tensor& im : images) {
    WSNERF_USER_CHECK(im.defined() && im.dim() == 3 && im.size(2) == 3,
                      "probe quality: images must be HxWx3, got ",
                      im.defined() ? im.sizes() : at::IntArrayRef{});
    WSNERF_USER_CHECK(im.sizes() == images[0].sizes(), "probe quality: images differ in size (",
                      im.sizes(), " vs ", images[0].sizes(), ")");
  }
  const Impl& s = *impl_;
  if (s.niqe) {
    std::vector<Eigen::MatrixXd> per_image;
    int64_t rows = 0;
    for (const at::Tensor& im : images) {
      per_image.push_back(NiqeFeatures(NiqeGrayImage(im, s.niqe_gray), s.block_size));
      rows += per_image.back().rows();
    }
    Eigen::MatrixXd pooled(rows, per_image[0].cols());
    int64_t r = 0;
    for (const Eigen::MatrixXd& f : per_image) {
      pooled.middleRows(r, f.rows()) = f;
      r += f.rows();
    }
    return -NiqeDistance(pooled, *s.niqe);
  }
  // In image order, so the sum is the same every time.
  double sum = 0.0;
  for (const at::Tensor& im : images) sum += s.arniqa ? s.arniqa->Score(im) : s.onnx->Quality(im);
  return sum / static_cast<double>(images.size());
}

Json ProbeQuality::record() const { return impl_->record; }

}  // namespace wsnerf
