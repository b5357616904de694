#pragma once
// LPIPS v0.1 (Zhang et al. 2018; richzhang/PerceptualSimilarity lpips/lpips.py), alex and vgg,
// computed with ATen ops. Pipeline: x in [-1,1]; scaling layer (x - shift) / scale with
// shift (-0.030,-0.088,-0.188), scale (0.458,0.448,0.450); trunk taps (alex relu1..relu5,
// vgg relu1_2, relu2_2, relu3_3, relu4_3, relu5_3); per tap unit normalisation over channels
// f / (sqrt(sum f^2) + 1e-10); squared difference; bias-free 1x1 lin; spatial mean; sum over taps.
//
// Weights: one safetensors file with the state_dict key names of the lpips package's LPIPS module
// (tools/export_weights.py writes it from lpips.LPIPS(net=...).state_dict()):
//   alex trunk: net.slice1.0.{weight,bias}  net.slice2.3.*  net.slice3.6.*  net.slice4.8.*
//               net.slice5.10.*  (torchvision alexnet features.{0,3,6,8,10})
//   vgg trunk:  net.slice1.{0,2}.*  net.slice2.{5,7}.*  net.slice3.{10,12,14}.*
//               net.slice4.{17,19,21}.*  net.slice5.{24,26,28}.*  (vgg16 features indices)
//   lin layers: lin{0..4}.model.1.weight  [1, C_k, 1, 1]
//   optional:   scaling_layer.shift / scaling_layer.scale [1,3,1,1] (checked against the constants)

#include <ATen/ATen.h>

#include <map>
#include <string>
#include <vector>

#include "core/enum_names.h"
#include "core/json_config.h"

namespace wsnerf {

enum class LpipsNet { kAlex, kVgg };
WSNERF_ENUM_NAMES(LpipsNet, {
    {LpipsNet::kAlex, "alex"}, {LpipsNet::kVgg, "vgg"}, {LpipsNet::kVgg, "vgg16"}})
std::string LpipsNetName(LpipsNet net);  // "alex" | "vgg"
LpipsNet ParseLpipsNet(const std::string& name);
std::string LpipsWeightFileName(LpipsNet net);  // "lpips_alex.safetensors" ...

// Channels of the five taps: alex 64,192,384,256,256; vgg 64,128,256,512,512.
std::vector<int64_t> LpipsTapChannels(LpipsNet net);

// Expected key names and shapes of a weight file for `net`.
std::map<std::string, std::vector<int64_t>> LpipsExpectedTensors(LpipsNet net);

class Lpips {
 public:
  // Validates every key and shape; a missing or malformed file throws FileError/UserError.
  static Lpips FromFile(const std::string& path, LpipsNet net);
  // From tensors already in memory (tests, benchmarks with random weights).
  static Lpips FromTensors(const std::map<std::string, at::Tensor>& tensors, LpipsNet net,
                           const std::string& context);

  // pred, gt: HxWx3 float in [0,1] (mapped to [-1,1] inside, as normalize=True). Returns the
  // distance (lower is better). Inputs must be at least 16x16 (alex) / 32x32 (vgg).
  double Distance(const at::Tensor& pred, const at::Tensor& gt) const;
  // NCHW inputs already in [-1,1]; returns N distances. Runs on the tensors' device.
  at::Tensor Forward(const at::Tensor& in0, const at::Tensor& in1) const;
  // Per-tap values (before the sum), for tests.
  std::vector<at::Tensor> PerLayer(const at::Tensor& in0, const at::Tensor& in1) const;
  // The trunk's five taps of a [-1,1] NCHW input after the scaling layer, for tests.
  std::vector<at::Tensor> Features(const at::Tensor& x) const;

  LpipsNet net() const { return net_; }
  const at::Tensor& LinWeight(int k) const { return lin_[k]; }
  Lpips To(const at::Device& device) const;

 private:
  struct Conv {
    at::Tensor weight, bias;
    int64_t stride = 1, padding = 1;
  };
  LpipsNet net_ = LpipsNet::kAlex;
  std::vector<Conv> convs_;   // in trunk order
  std::vector<at::Tensor> lin_;
};

// The scaling layer constants (RGB).
extern const double kLpipsShift[3];
extern const double kLpipsScale[3];

}  // namespace wsnerf
