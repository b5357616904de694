#pragma once
// Evaluation protocols: named sets of metrics with fixed conventions (SPEC section 4).
//   blurrf        psnr, ssim_deblurnerf, lpips_alex; predictions quantised to 8 bits first
//                 (renders are compared as saved PNGs to GT PNGs). Default for Tables I/II.
//   nerfbaselines psnr, ssim_gauss, lpips_alex, lpips_vgg.
//   real          niqe, arniqa (no reference needed).
// CustomProtocol(list) evaluates any list of metrics instead (`wsnerf eval --metrics a,b`), the
// generic ONNX no-reference metric "onnx:FILE" included (metrics/onnx_nriqa.h).
//
// Typical use (one evaluator per run: it loads the weights once):
//   MetricResources resources;  resources.models_dir = ResolveModelsDir(flag);
//   MetricEvaluator evaluator("blurrf", resources);
//   ImageMetrics m = evaluator.Evaluate(render, &gt);     // per image
//   EvaluationSummary summary(evaluator);  summary.Add("000", m);  ...  summary.ToJson();
// A metric whose weights are missing is reported absent (value nullopt, "absent" in JSON,
// weights record "absent"), never computed from random weights.

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/json_config.h"
#include "metrics/arniqa.h"
#include "metrics/niqe.h"

namespace wsnerf {

struct Protocol {
  std::string name;
  std::string description;
  std::vector<std::string> metrics;  // registry names, in table order
  bool quantize_pred_to_8bit = false;
  bool needs_reference = true;       // false when all metrics are no-reference
};

const std::vector<Protocol>& Protocols();
const Protocol& FindProtocol(const std::string& name);  // UserError listing the known ones
// "custom": the given metrics in that order (registered names or onnx:FILE; each checked, no
// duplicates), predictions not quantised, a reference needed when any metric is full-reference.
Protocol CustomProtocol(const std::vector<std::string>& metrics);

// Where the weights come from. Explicit paths win over files found in models_dir.
struct MetricResources {
  std::string models_dir;       // already resolved (see core/weights.h ResolveModelsDir)
  std::string lpips_alex_path;  // default models_dir/lpips_alex.safetensors
  std::string lpips_vgg_path;   // default models_dir/lpips_vgg.safetensors
  std::string arniqa_path;      // default models_dir/arniqa_koniq.onnx (+ .regressor.json)
  // NIQE pristine model (.mat of the official release or our .json): default
  // models_dir/niqe_modelparameters.mat, else the official model shipped in metrics/data/
  // (metrics/niqe_bundled_model.h), else absent.
  std::string niqe_model_path;
  // false: without niqe_model_path or a models_dir file, NIQE is absent (the earlier behaviour).
  bool use_bundled_niqe = true;
  NiqeOptions niqe;
  ArniqaOptions arniqa;
  void Check() const;
};

// Values of one image: metric name -> value (nullopt = absent).
using ImageMetrics = std::map<std::string, std::optional<double>>;

class MetricEvaluator {
 public:
  MetricEvaluator(const std::string& protocol, const MetricResources& resources);
  MetricEvaluator(const Protocol& protocol, const MetricResources& resources);
  ~MetricEvaluator();
  MetricEvaluator(MetricEvaluator&&) noexcept;

  const Protocol& protocol() const { return protocol_; }
  // pred: the render; gt: the reference, may be null only when the protocol needs none.
  // Throws UserError for mismatched sizes.
  ImageMetrics Evaluate(const Image& pred, const Image* gt) const;
  // Metric -> WeightsRecord-style JSON: {"file","sha256"} | "absent" | "none" (needs no weights);
  // arniqa: {"onnx": record, "regressor": record, "dataset", "score_range", "downscale"};
  // onnx:FILE: OnnxNriqa::Record() (sha256 of the model and of its JSON).
  Json WeightsJson() const;
  bool IsAbsent(const std::string& metric) const;

 private:
  struct Models;
  Protocol protocol_;
  std::unique_ptr<Models> models_;
};

// One-shot convenience (loads the weights each call).
ImageMetrics EvaluateProtocol(const std::string& protocol, const Image& pred, const Image* gt,
                              const MetricResources& resources);

// Per-image values and their means, as results.json stores them:
// {"protocol": name, "metrics": [...], "mean": {m: v|"absent"}, "per_image": {id: {m: v}},
//  "count": n, "weights": {m: record}}
class EvaluationSummary {
 public:
  explicit EvaluationSummary(const MetricEvaluator& evaluator);
  void Add(const std::string& image_id, const ImageMetrics& values);
  std::optional<double> Mean(const std::string& metric) const;
  Json ToJson() const;
  // Plain-text table: one row per image, a mean row; absent metrics shown as "absent".
  std::string Table() const;

 private:
  Protocol protocol_;
  Json weights_;
  std::vector<std::pair<std::string, ImageMetrics>> rows_;
};

Json ImageMetricsToJson(const ImageMetrics& values);

}  // namespace wsnerf
