#pragma once
// The metric registry: every metric the harness can compute, with its mode, direction,
// convention and the weight file it needs (SPEC section 4). Besides the registered names, any
// no-reference model given as an ONNX file is a metric named "onnx:FILE" (metrics/onnx_nriqa.h):
// its entry is read from the JSON beside the file.

#include <string>
#include <vector>

namespace wsnerf {

enum class MetricMode { kFullReference, kNoReference };
enum class MetricDirection { kHigherIsBetter, kLowerIsBetter };

struct MetricInfo {
  std::string name;         // key in results.json, e.g. "ssim_deblurnerf"
  std::string display;      // column title, e.g. "SSIM"
  MetricMode mode;
  MetricDirection direction;
  std::string convention;   // one line: whose code it matches
  std::string weight_file;  // file looked up in the models dir; "" when none is needed
};

const std::vector<MetricInfo>& MetricRegistry();
// Throws UserError listing the known names.
const MetricInfo& FindMetric(const std::string& name);
// A registered metric, or the entry of "onnx:FILE" (name and display from its JSON, mode
// no-reference, its orientation, weight_file = FILE); FileError when that JSON is bad or missing.
MetricInfo DescribeMetric(const std::string& name);
bool HigherIsBetter(const std::string& metric);

}  // namespace wsnerf
