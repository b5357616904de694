#pragma once
// A generic no-reference IQA metric: any model exported to ONNX, run through OpenCV's dnn module
// (as ARNIQA), with the conventions it was trained under in a small JSON beside the file. Selected
// as the metric `onnx:FILE` (`wsnerf eval --metrics onnx:/path/model.onnx`, the reward scorer).
//
// The JSON is `FILE.json` (model.onnx.json) or else `<stem>.json` (model.json):
//   {"format": "wsnerf-onnx-nriqa",
//    "name": "musiq_koniq",          short name for tables and records: [A-Za-z0-9_.-]+
//    "input_size": [H, W] | "any",   the network's input size; "any" = the image's own size
//    "resize": "none" | "bilinear" | "bicubic" | "area" | "center_crop",
//                                    how an image becomes a fixed input size (cv::resize
//                                    INTER_LINEAR / INTER_CUBIC / INTER_AREA, or the central
//                                    H x W window); "none" = the image must already have it
//    "color_order": "RGB" | "BGR",   channel order of the network input
//    "scale": 1.0,                   input = (pixel * scale - mean[c]) / std[c], pixel in [0,1]
//    "mean": [3], "std": [3],        per network input channel, i.e. after the colour reorder
//    "output_index": 0,              which graph output, in the ONNX file's output order
//    "output_name": "score",         optional, instead of output_index
//    "reduction": "single" | "mean" | "sum" | "min" | "max" | "first",
//                                    how the output's values become one number; "single"
//                                    requires exactly one value
//    "higher_is_better": true,       the model's orientation (required: never guessed)
//    "description": "..."}           optional free text
// Defaults: input_size "any", resize "none", RGB, scale 1, mean 0, std 1, output 0, "single".
// The input is one NCHW float tensor of batch 1. Unknown keys and bad values are errors naming the
// file and the field.

#include <ATen/ATen.h>

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "core/enum_names.h"
#include "core/json_config.h"

namespace wsnerf {

enum class OnnxResize { kNone, kBilinear, kBicubic, kArea, kCenterCrop };
WSNERF_ENUM_NAMES(OnnxResize, {
    {OnnxResize::kNone, "none"}, {OnnxResize::kBilinear, "bilinear"},
    {OnnxResize::kBicubic, "bicubic"}, {OnnxResize::kArea, "area"},
    {OnnxResize::kCenterCrop, "center_crop"}})
enum class OnnxReduction { kSingle, kMean, kSum, kMin, kMax, kFirst };
WSNERF_ENUM_NAMES(OnnxReduction, {
    {OnnxReduction::kSingle, "single"}, {OnnxReduction::kMean, "mean"},
    {OnnxReduction::kSum, "sum"}, {OnnxReduction::kMin, "min"}, {OnnxReduction::kMax, "max"},
    {OnnxReduction::kFirst, "first"}})

struct OnnxNriqaConfig {
  // Short name for tables and records.
  std::string name;
  // Fixed network input size; 0 x 0 = "any" (the image's own size).
  int input_height = 0;
  int input_width = 0;
  // How an image is brought to the fixed input size.
  OnnxResize resize = OnnxResize::kNone;
  // Channel order of the network input (false: RGB).
  bool bgr = false;
  // input = (pixel * scale - mean[c]) / std_dev[c], per network input channel.
  double scale = 1.0;
  std::array<double, 3> mean = {0.0, 0.0, 0.0};
  std::array<double, 3> std_dev = {1.0, 1.0, 1.0};  // the JSON field "std"
  // Graph output used (file order), unless output_name is set.
  int output_index = 0;
  std::string output_name;
  // How the output's values become the score.
  OnnxReduction reduction = OnnxReduction::kSingle;
  // Orientation of the model's score.
  bool higher_is_better = true;
  std::string description;
  // The JSON file it came from (for messages and the record).
  std::string path;
  // Throws FileError(path, ...) naming the offending field.
  void Check() const;
  bool AnySize() const { return input_height == 0 && input_width == 0; }
};

OnnxNriqaConfig ReadOnnxNriqaConfig(const std::string& path);
// The config that belongs to an ONNX file: FILE.json when it exists, else <stem>.json; FileError
// naming both candidates when neither exists.
std::string OnnxNriqaConfigPathFor(const std::string& onnx_path);
std::string OnnxResizeName(OnnxResize resize);
std::string OnnxReductionName(OnnxReduction reduction);

// Names read from the ONNX protobuf itself (OpenCV does not expose the graph's output order):
// graph inputs that are not initializers, and the graph outputs, in file order.
struct OnnxGraphInfo {
  std::vector<std::string> inputs;
  std::vector<std::string> outputs;
};
// FileError for files that are not a well-formed ONNX ModelProto with a graph.
OnnxGraphInfo ReadOnnxGraphInfo(const std::string& onnx_path);
OnnxGraphInfo ParseOnnxGraphInfo(const std::string& bytes, const std::string& name);

// "onnx:FILE" metric names.
bool IsOnnxMetricName(const std::string& metric);
// The FILE of "onnx:FILE"; UserError when the name is not of that form or FILE is empty.
std::string OnnxMetricPath(const std::string& metric);

class OnnxNriqa {
 public:
  // The ONNX file and its config beside it (OnnxNriqaConfigPathFor).
  static OnnxNriqa FromFile(const std::string& onnx_path);
  static OnnxNriqa FromFiles(const std::string& onnx_path, const std::string& config_path);

  // The model's score of an HxWx3 [0,1] sRGB image, in the model's own orientation.
  double Score(const at::Tensor& hwc) const;
  // Oriented so that higher is better: Score, or -Score when the model's lower is better.
  double Quality(const at::Tensor& hwc) const;
  // The 1 x 3 x h x w network input for an image (resized, reordered, normalised); for tests.
  at::Tensor Preprocess(const at::Tensor& hwc) const;

  const OnnxNriqaConfig& config() const { return config_; }
  const std::string& output_name() const { return output_name_; }
  // {"onnx": {"file","sha256"}, "config": {"file","sha256"}, "name", "higher_is_better",
  //  "input_size", "resize", "color_order", "scale", "mean", "std", "output", "reduction"}
  Json Record() const;

 private:
  struct Net;
  std::shared_ptr<Net> net_;
  OnnxNriqaConfig config_;
  std::string onnx_path_;
  std::string output_name_;
};

}  // namespace wsnerf
