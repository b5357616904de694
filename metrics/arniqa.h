#pragma once
// ARNIQA (Agnolucci et al., WACV 2024) through OpenCV's dnn module. The encoder (torchvision
// ResNet-50 without fc: output N x D x 1 x 1, D = 2048) runs from an ONNX file on the full image
// and on a half-scale copy; each feature is L2-normalised (eps 1e-12), the two are concatenated
// (full scale first, 2D values) and a linear regressor gives s = w . f + b, scaled to
// (s - lo) / (hi - lo) (KonIQ: lo 1, hi 100, as pyiqa's default `arniqa`). Input preprocessing:
// RGB [0,1], ImageNet normalisation after the downscale.
//
// Files (tools/export_weights.py): `arniqa_<dataset>.onnx` (encoder, one input NCHW, one output)
// and beside it `arniqa_<dataset>.regressor.json`:
//   {"format": "wsnerf-arniqa-regressor", "dataset": "koniq10k", "feature_dim": D,
//    "weights": [2D floats], "bias": b, "score_range": [lo, hi], "lower_better": false}
// OpenCV 4.6 cannot import graphs with Identity nodes aliasing initializers (torch's exporter
// emits them when folded initializers coincide); the exporter strips them, and the loader here
// reports such a file with that explanation.

#include <ATen/ATen.h>

#include <memory>
#include <string>
#include <vector>

#include "core/enum_names.h"
#include "core/json_config.h"

namespace wsnerf {

enum class ArniqaDownscale {
  kBilinear,  // pyiqa: F.interpolate(scale 0.5, bilinear, align_corners=False, no antialias)
  kBicubic,   // paper / test.py: PIL resize((w//2, h//2)) bicubic (antialiased), in float
};
WSNERF_ENUM_NAMES(ArniqaDownscale, {
    {ArniqaDownscale::kBilinear, "bilinear"}, {ArniqaDownscale::kBicubic, "bicubic"}})
ArniqaDownscale ParseArniqaDownscale(const std::string& name);  // "bilinear" | "bicubic"
std::string ArniqaDownscaleName(ArniqaDownscale method);

struct ArniqaOptions {
  ArniqaDownscale downscale = ArniqaDownscale::kBilinear;  // how the half-scale copy is made
  void Check() const {}
};

struct ArniqaRegressor {
  std::string dataset;          // e.g. "koniq10k"
  int64_t feature_dim = 0;      // D of one scale
  std::vector<double> weights;  // 2D
  double bias = 0.0;
  double range_lo = 1.0, range_hi = 100.0;
  bool lower_better = false;    // DMOS datasets: score = 1 - scaled
  std::string path, sha256;
};
ArniqaRegressor ReadArniqaRegressor(const std::string& path);
// The regressor file that belongs to an ONNX file: "<stem>.regressor.json".
std::string ArniqaRegressorPathFor(const std::string& onnx_path);

// Half-scale copies used by ARNIQA (HxWx3 float in, floor(H/2) x floor(W/2) x 3 out).
at::Tensor ArniqaDownscaleImage(const at::Tensor& hwc, ArniqaDownscale method);

class Arniqa {
 public:
  // Loads the ONNX encoder and its regressor; errors name the file.
  static Arniqa FromFiles(const std::string& onnx_path, const std::string& regressor_path,
                          const ArniqaOptions& options = {});
  // Quality of an HxWx3 [0,1] image, higher is better (after the dataset scaling).
  double Score(const at::Tensor& hwc) const;
  // The raw regressor output s (before scaling), for tests.
  double RawScore(const at::Tensor& hwc) const;
  // The encoder feature (D, not normalised) of an HxWx3 image, for tests.
  std::vector<float> EncoderFeature(const at::Tensor& hwc) const;
  const ArniqaRegressor& regressor() const { return regressor_; }
  Json Record() const;  // {"onnx": WeightsRecord, "regressor": WeightsRecord, "downscale": ...}

 private:
  struct Net;
  std::shared_ptr<Net> net_;
  ArniqaRegressor regressor_;
  ArniqaOptions options_;
  std::string onnx_path_;
};

}  // namespace wsnerf
