#include "metrics/protocol.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <optional>

#include "core/error.h"
#include "core/weights.h"
#include "metrics/lpips.h"
#include "metrics/metric_registry.h"
#include "metrics/niqe_bundled_model.h"
#include "metrics/onnx_nriqa.h"
#include "metrics/psnr.h"
#include "metrics/ssim.h"

namespace wsnerf {

const std::vector<Protocol>& Protocols() {
  static const std::vector<Protocol> kProtocols = {
      {"blurrf",
       "BlurRF / Deblur-NeRF tables: PSNR, Deblur-NeRF SSIM, LPIPS alex on 8-bit renders vs GT",
       {"psnr", "ssim_deblurnerf", "lpips_alex"}, true, true},
      {"nerfbaselines", "nerfbaselines conventions: PSNR, Gaussian SSIM, LPIPS alex and vgg",
       {"psnr", "ssim_gauss", "lpips_alex", "lpips_vgg"}, false, true},
      {"real", "no-reference quality of real-scene renders: NIQE (lower better), ARNIQA",
       {"niqe", "arniqa"}, false, false},
      {"all", "every convention side by side (the renders' NIQE/ARNIQA included)",
       {"psnr", "psnr_chmean", "ssim_deblurnerf", "ssim_gauss", "ssim_matlab", "lpips_alex",
        "lpips_vgg", "niqe", "arniqa"},
       false, true},
  };
  return kProtocols;
}

const Protocol& FindProtocol(const std::string& name) {
  std::string known;
  for (const Protocol& p : Protocols()) {
    if (p.name == name) return p;
    known += (known.empty() ? "" : ", ") + p.name;
  }
  throw UserError("unknown protocol '" + name + "' (known: " + known + ")");
}

Protocol CustomProtocol(const std::vector<std::string>& metrics) {
  WSNERF_USER_CHECK(!metrics.empty(), "custom metric list is empty");
  Protocol p;
  p.name = "custom";
  p.description = "metrics chosen by name";
  p.needs_reference = false;
  for (const std::string& m : metrics) {
    WSNERF_USER_CHECK(std::count(metrics.begin(), metrics.end(), m) == 1, "metric '", m,
                      "' is listed twice");
    if (DescribeMetric(m).mode == MetricMode::kFullReference) p.needs_reference = true;
    p.metrics.push_back(m);
  }
  return p;
}

void MetricResources::Check() const {
  niqe.Check();
  arniqa.Check();
}

namespace {

// An explicit path must exist; otherwise the file is looked up in the models folder.
std::optional<std::string> Resolve(const std::string& explicit_path, const std::string& models_dir,
                                   const std::string& file_name, const char* what) {
  if (!explicit_path.empty()) {
    WSNERF_FILE_CHECK(std::filesystem::is_regular_file(explicit_path), explicit_path, what,
                      " file not found");
    return explicit_path;
  }
  if (models_dir.empty()) return std::nullopt;
  return FindWeightFile(models_dir, file_name);
}

}  // namespace

struct MetricEvaluator::Models {
  std::optional<Lpips> lpips_alex, lpips_vgg;
  std::optional<NiqeModel> niqe;
  std::optional<Arniqa> arniqa;
  std::map<std::string, OnnxNriqa> onnx;  // by metric name "onnx:FILE"
  NiqeOptions niqe_options;
  Json weights = Json::object();
};

MetricEvaluator::MetricEvaluator(const std::string& protocol, const MetricResources& resources)
    : MetricEvaluator(FindProtocol(protocol), resources) {}

MetricEvaluator::MetricEvaluator(const Protocol& protocol, const MetricResources& resources)
    : protocol_(protocol), models_(std::make_unique<Models>()) {
  resources.Check();
  models_->niqe_options = resources.niqe;
  for (const std::string& metric : protocol_.metrics) {
    const MetricInfo info = DescribeMetric(metric);
    Json& record = models_->weights[metric];
    if (IsOnnxMetricName(metric)) {
      // Named explicitly: a missing file or config is an error, never "absent".
      const OnnxNriqa& model =
          models_->onnx.emplace(metric, OnnxNriqa::FromFile(OnnxMetricPath(metric))).first->second;
      record = model.Record();
    } else if (info.weight_file.empty()) {
      record = "none";
    } else if (metric == "lpips_alex" || metric == "lpips_vgg") {
      const bool alex = metric == "lpips_alex";
      const auto path = Resolve(alex ? resources.lpips_alex_path : resources.lpips_vgg_path,
                                resources.models_dir, info.weight_file, "LPIPS weights");
      if (path) {
        (alex ? models_->lpips_alex : models_->lpips_vgg) =
            Lpips::FromFile(*path, alex ? LpipsNet::kAlex : LpipsNet::kVgg);
      }
      record = WeightsRecord(path);
    } else if (metric == "niqe") {
      auto path = Resolve(resources.niqe_model_path, resources.models_dir, info.weight_file,
                          "NIQE model");
      const bool bundled = !path && resources.use_bundled_niqe;
      if (bundled) path = BundledNiqeModelPath();
      if (path) models_->niqe = ReadNiqeModel(*path);
      record = WeightsRecord(path);
      if (path && bundled) record["bundled"] = true;
    } else if (metric == "arniqa") {
      const auto path =
          Resolve(resources.arniqa_path, resources.models_dir, info.weight_file, "ARNIQA encoder");
      if (path) {
        models_->arniqa = Arniqa::FromFiles(*path, ArniqaRegressorPathFor(*path), resources.arniqa);
        record = models_->arniqa->Record();
      } else {
        record = WeightsRecord(std::nullopt);
      }
    } else {
      WSNERF_CHECK(false, "metric ", metric, " has weights but no loader");
    }
  }
}

MetricEvaluator::~MetricEvaluator() = default;
MetricEvaluator::MetricEvaluator(MetricEvaluator&&) noexcept = default;

bool MetricEvaluator::IsAbsent(const std::string& metric) const {
  if (metric == "lpips_alex") return !models_->lpips_alex;
  if (metric == "lpips_vgg") return !models_->lpips_vgg;
  if (metric == "niqe") return !models_->niqe;
  if (metric == "arniqa") return !models_->arniqa;
  if (IsOnnxMetricName(metric)) return models_->onnx.count(metric) == 0;
  FindMetric(metric);
  return false;
}

Json MetricEvaluator::WeightsJson() const { return models_->weights; }

ImageMetrics MetricEvaluator::Evaluate(const Image& pred_in, const Image* gt_in) const {
  WSNERF_USER_CHECK(!pred_in.Empty(), "evaluate: empty prediction image");
  WSNERF_USER_CHECK(gt_in != nullptr || !protocol_.needs_reference, "protocol '", protocol_.name,
                    "' needs a ground-truth image");
  // Metrics are defined on sRGB values in [0,1].
  const Image pred = pred_in.color_space == ColorSpace::kSrgb ? pred_in : ToSrgb(pred_in);
  at::Tensor p = pred.data.to(at::kCPU, at::kFloat).clamp(0.0, 1.0);
  if (protocol_.quantize_pred_to_8bit) p = QuantizeTo8Bit(p);
  at::Tensor g;
  if (gt_in != nullptr) {
    const Image gt = gt_in->color_space == ColorSpace::kSrgb ? *gt_in : ToSrgb(*gt_in);
    g = gt.data.to(at::kCPU, at::kFloat).clamp(0.0, 1.0);
    WSNERF_USER_CHECK(p.sizes() == g.sizes(), "evaluate: prediction is ", p.size(1), "x",
                      p.size(0), "x", p.size(2), " but ground truth is ", g.size(1), "x",
                      g.size(0), "x", g.size(2), " (WxHxC)");
  }
  ImageMetrics out;
  for (const std::string& metric : protocol_.metrics) {
    std::optional<double> v;
    if (metric == "psnr") {
      v = Psnr(p, g);
    } else if (metric == "psnr_chmean") {
      v = PsnrChannelMean(p, g);
    } else if (metric.rfind("ssim_", 0) == 0) {
      v = Ssim(p, g, ParseSsimConvention(metric));
    } else if (metric == "lpips_alex") {
      if (models_->lpips_alex) v = models_->lpips_alex->Distance(p, g);
    } else if (metric == "lpips_vgg") {
      if (models_->lpips_vgg) v = models_->lpips_vgg->Distance(p, g);
    } else if (metric == "niqe") {
      if (models_->niqe) v = Niqe(p, *models_->niqe, models_->niqe_options);
    } else if (metric == "arniqa") {
      if (models_->arniqa) v = models_->arniqa->Score(p);
    } else if (IsOnnxMetricName(metric)) {
      v = models_->onnx.at(metric).Score(p);
    } else {
      WSNERF_CHECK(false, "metric ", metric, " has no implementation");
    }
    out[metric] = v;
  }
  return out;
}

ImageMetrics EvaluateProtocol(const std::string& protocol, const Image& pred, const Image* gt,
                              const MetricResources& resources) {
  return MetricEvaluator(protocol, resources).Evaluate(pred, gt);
}

namespace {

Json ValueJson(const std::optional<double>& v) {
  if (!v) return "absent";
  if (std::isnan(*v)) return "nan";
  if (std::isinf(*v)) return *v > 0 ? "inf" : "-inf";
  return *v;
}

}  // namespace

Json ImageMetricsToJson(const ImageMetrics& values) {
  Json j = Json::object();
  for (const auto& [k, v] : values) j[k] = ValueJson(v);
  return j;
}

EvaluationSummary::EvaluationSummary(const MetricEvaluator& evaluator)
    : protocol_(evaluator.protocol()), weights_(evaluator.WeightsJson()) {}

void EvaluationSummary::Add(const std::string& image_id, const ImageMetrics& values) {
  rows_.push_back({image_id, values});
}

std::optional<double> EvaluationSummary::Mean(const std::string& metric) const {
  double sum = 0.0;
  int64_t n = 0;
  for (const auto& [id, values] : rows_) {
    auto it = values.find(metric);
    if (it == values.end() || !it->second) continue;
    sum += *it->second;
    ++n;
  }
  if (n == 0) return std::nullopt;
  return sum / static_cast<double>(n);
}

Json EvaluationSummary::ToJson() const {
  Json j;
  j["protocol"] = protocol_.name;
  j["metrics"] = protocol_.metrics;
  Json mean = Json::object();
  for (const std::string& m : protocol_.metrics) mean[m] = ValueJson(Mean(m));
  j["mean"] = mean;
  Json per_image = Json::object();
  for (const auto& [id, values] : rows_) per_image[id] = ImageMetricsToJson(values);
  j["per_image"] = per_image;
  j["count"] = rows_.size();
  j["weights"] = weights_;
  return j;
}

std::string EvaluationSummary::Table() const {
  auto cell = [](const std::optional<double>& v) {
    if (!v) return std::string("absent");
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.6g", *v);
    return std::string(buf);
  };
  size_t id_width = 5;
  for (const auto& [id, values] : rows_) id_width = std::max(id_width, id.size());
  std::string out;
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%-*s", static_cast<int>(id_width), "image");
  out += buf;
  for (const std::string& m : protocol_.metrics) {
    std::snprintf(buf, sizeof(buf), "  %16s", (m + (HigherIsBetter(m) ? " ^" : " v")).c_str());
    out += buf;
  }
  out += "\n";
  auto row = [&](const std::string& id, const std::function<std::optional<double>(const std::string&)>& get) {
    std::snprintf(buf, sizeof(buf), "%-*s", static_cast<int>(id_width), id.c_str());
    out += buf;
    for (const std::string& m : protocol_.metrics) {
      std::snprintf(buf, sizeof(buf), "  %16s", cell(get(m)).c_str());
      out += buf;
    }
    out += "\n";
  };
  for (const auto& entry : rows_) {
    // entry.second, not a structured binding: clang before 16 cannot capture one in a lambda.
    const auto& values = entry.second;
    row(entry.first, [&](const std::string& m) -> std::optional<double> {
      auto it = values.find(m);
      return it == values.end() ? std::nullopt : it->second;
    });
  }
  row("mean", [&](const std::string& m) { return Mean(m); });
  return out;
}

}  // namespace wsnerf
