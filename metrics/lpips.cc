#include "metrics/lpips.h"

#include <cmath>

#include "core/error.h"
#include "core/safetensors.h"
#include "metrics/psnr.h"

namespace wsnerf {

const double kLpipsShift[3] = {-0.030, -0.088, -0.188};
const double kLpipsScale[3] = {0.458, 0.448, 0.450};

namespace {

struct ConvSpec {
  const char* key;  // prefix of weight/bias
  int64_t in, out, kernel, stride, padding;
  bool pool_before;  // max-pool before this conv
  bool tap_after;    // a tap (after the ReLU) follows this conv
};

// torchvision alexnet().features and vgg16().features, split into LPIPS's five slices.
const std::vector<ConvSpec>& Specs(LpipsNet net) {
  static const std::vector<ConvSpec> kAlex = {
      {"net.slice1.0", 3, 64, 11, 4, 2, false, true},
      {"net.slice2.3", 64, 192, 5, 1, 2, true, true},
      {"net.slice3.6", 192, 384, 3, 1, 1, true, true},
      {"net.slice4.8", 384, 256, 3, 1, 1, false, true},
      {"net.slice5.10", 256, 256, 3, 1, 1, false, true},
  };
  static const std::vector<ConvSpec> kVgg = {
      {"net.slice1.0", 3, 64, 3, 1, 1, false, false},
      {"net.slice1.2", 64, 64, 3, 1, 1, false, true},
      {"net.slice2.5", 64, 128, 3, 1, 1, true, false},
      {"net.slice2.7", 128, 128, 3, 1, 1, false, true},
      {"net.slice3.10", 128, 256, 3, 1, 1, true, false},
      {"net.slice3.12", 256, 256, 3, 1, 1, false, false},
      {"net.slice3.14", 256, 256, 3, 1, 1, false, true},
      {"net.slice4.17", 256, 512, 3, 1, 1, true, false},
      {"net.slice4.19", 512, 512, 3, 1, 1, false, false},
      {"net.slice4.21", 512, 512, 3, 1, 1, false, true},
      {"net.slice5.24", 512, 512, 3, 1, 1, true, false},
      {"net.slice5.26", 512, 512, 3, 1, 1, false, false},
      {"net.slice5.28", 512, 512, 3, 1, 1, false, true},
  };
  return net == LpipsNet::kAlex ? kAlex : kVgg;
}

at::Tensor ScalingShift(const at::TensorOptions& o) {
  return at::tensor({kLpipsShift[0], kLpipsShift[1], kLpipsShift[2]}, o.dtype(at::kDouble))
      .to(o.dtype())
      .view({1, 3, 1, 1});
}
at::Tensor ScalingScale(const at::TensorOptions& o) {
  return at::tensor({kLpipsScale[0], kLpipsScale[1], kLpipsScale[2]}, o.dtype(at::kDouble))
      .to(o.dtype())
      .view({1, 3, 1, 1});
}

// lpips.normalize_tensor: unit norm over channels, eps 1e-10 added to the norm.
at::Tensor NormalizeTensor(const at::Tensor& f) {
  return f / (at::sqrt((f * f).sum(1, /*keepdim=*/true)) + 1e-10);
}

}  // namespace

std::string LpipsNetName(LpipsNet net) { return EnumName(net); }

LpipsNet ParseLpipsNet(const std::string& name) {
  return ParseEnum<LpipsNet>(name, "LPIPS network");
}

std::string LpipsWeightFileName(LpipsNet net) {
  return "lpips_" + LpipsNetName(net) + ".safetensors";
}

std::vector<int64_t> LpipsTapChannels(LpipsNet net) {
  if (net == LpipsNet::kAlex) return {64, 192, 384, 256, 256};
  return {64, 128, 256, 512, 512};
}

std::map<std::string, std::vector<int64_t>> LpipsExpectedTensors(LpipsNet net) {
  std::map<std::string, std::vector<int64_t>> out;
  for (const ConvSpec& s : Specs(net)) {
    out[std::string(s.key) + ".weight"] = {s.out, s.in, s.kernel, s.kernel};
    out[std::string(s.key) + ".bias"] = {s.out};
  }
  const std::vector<int64_t> channels = LpipsTapChannels(net);
  for (size_t k = 0; k < channels.size(); ++k) {
    out["lin" + std::to_string(k) + ".model.1.weight"] = {1, channels[k], 1, 1};
  }
  return out;
}

Lpips Lpips::FromTensors(const std::map<std::string, at::Tensor>& tensors, LpipsNet net,
                         const std::string& context) {
  auto get = [&](const std::string& key, const std::vector<int64_t>& shape) {
    auto it = tensors.find(key);
    WSNERF_USER_CHECK(it != tensors.end(), context, ": missing tensor '", key, "' (LPIPS ",
                      LpipsNetName(net), ")");
    WSNERF_USER_CHECK(it->second.sizes() == at::IntArrayRef(shape), context, ": tensor '", key,
                      "' has shape ", it->second.sizes(), ", expected ", at::IntArrayRef(shape));
    at::Tensor t = it->second.to(at::kFloat).contiguous();
    WSNERF_USER_CHECK(at::isfinite(t).all().item<bool>(), context, ": tensor '", key,
                      "' has non-finite values");
    return t;
  };
  Lpips lpips;
  lpips.net_ = net;
  for (const ConvSpec& s : Specs(net)) {
    Conv conv;
    conv.weight = get(std::string(s.key) + ".weight", {s.out, s.in, s.kernel, s.kernel});
    conv.bias = get(std::string(s.key) + ".bias", {s.out});
    conv.stride = s.stride;
    conv.padding = s.padding;
    lpips.convs_.push_back(conv);
  }
  const std::vector<int64_t> channels = LpipsTapChannels(net);
  for (size_t k = 0; k < channels.size(); ++k) {
    lpips.lin_.push_back(get("lin" + std::to_string(k) + ".model.1.weight", {1, channels[k], 1, 1}));
  }
  // The scaling layer is a constant of LPIPS v0.1; a file that carries it must agree.
  for (const char* name : {"scaling_layer.shift", "scaling_layer.scale"}) {
    auto it = tensors.find(name);
    if (it == tensors.end()) continue;
    const at::Tensor expected = std::string(name) == "scaling_layer.shift"
                                    ? ScalingShift(at::TensorOptions().dtype(at::kFloat))
                                    : ScalingScale(at::TensorOptions().dtype(at::kFloat));
    WSNERF_USER_CHECK(it->second.numel() == 3 &&
                          at::allclose(it->second.to(at::kFloat).reshape({1, 3, 1, 1}), expected,
                                       1e-6, 1e-6),
                      context, ": '", name, "' differs from the LPIPS v0.1 constants");
  }
  return lpips;
}

Lpips Lpips::FromFile(const std::string& path, LpipsNet net) {
  const SafetensorsFile file = ReadSafetensors(path);
  return FromTensors(file.tensors, net, path);
}

Lpips Lpips::To(const at::Device& device) const {
  Lpips out = *this;
  for (Conv& c : out.convs_) {
    c.weight = c.weight.to(device);
    c.bias = c.bias.to(device);
  }
  for (at::Tensor& l : out.lin_) l = l.to(device);
  return out;
}

std::vector<at::Tensor> Lpips::Features(const at::Tensor& x) const {
  const std::vector<ConvSpec>& specs = Specs(net_);
  at::Tensor h = (x - ScalingShift(x.options())) / ScalingScale(x.options());
  std::vector<at::Tensor> taps;
  for (size_t i = 0; i < specs.size(); ++i) {
    if (specs[i].pool_before) {
      // alex: MaxPool2d(3, 2); vgg: MaxPool2d(2, 2).
      h = net_ == LpipsNet::kAlex ? at::max_pool2d(h, {3, 3}, {2, 2})
                                  : at::max_pool2d(h, {2, 2}, {2, 2});
    }
    h = at::relu(at::conv2d(h, convs_[i].weight, convs_[i].bias, {convs_[i].stride},
                            {convs_[i].padding}));
    if (specs[i].tap_after) taps.push_back(h);
  }
  return taps;
}

std::vector<at::Tensor> Lpips::PerLayer(const at::Tensor& in0, const at::Tensor& in1) const {
  WSNERF_USER_CHECK(in0.dim() == 4 && in0.size(1) == 3 && in0.sizes() == in1.sizes(),
                    "lpips: inputs must be Nx3xHxW of equal shape, got ", in0.sizes(), " and ",
                    in1.sizes());
  const int64_t min_side = net_ == LpipsNet::kAlex ? 16 : 32;
  WSNERF_USER_CHECK(in0.size(2) >= min_side && in0.size(3) >= min_side, "lpips (",
                    LpipsNetName(net_), "): image ", in0.size(2), "x", in0.size(3),
                    " is smaller than ", min_side, "x", min_side);
  at::NoGradGuard no_grad;
  const std::vector<at::Tensor> f0 = Features(in0.to(at::kFloat));
  const std::vector<at::Tensor> f1 = Features(in1.to(at::kFloat));
  std::vector<at::Tensor> layers;
  for (size_t k = 0; k < f0.size(); ++k) {
    const at::Tensor diff = (NormalizeTensor(f0[k]) - NormalizeTensor(f1[k])).pow(2);
    const at::Tensor lin = at::conv2d(diff, lin_[k]);  // 1x1, no bias
    layers.push_back(lin.mean({2, 3}, /*keepdim=*/true));
  }
  return layers;
}

at::Tensor Lpips::Forward(const at::Tensor& in0, const at::Tensor& in1) const {
  const std::vector<at::Tensor> layers = PerLayer(in0, in1);
  at::Tensor sum = layers[0];
  for (size_t k = 1; k < layers.size(); ++k) sum = sum + layers[k];
  return sum.view({-1});
}

double Lpips::Distance(const at::Tensor& pred, const at::Tensor& gt) const {
  CheckSameImageShape(pred, gt, "lpips");
  WSNERF_USER_CHECK(pred.size(2) == 3, "lpips: needs 3 channels, got ", pred.size(2));
  const at::Device device = lin_[0].device();
  auto prep = [&](const at::Tensor& hwc) {
    return (hwc.to(at::kFloat).permute({2, 0, 1}).unsqueeze(0) * 2.0 - 1.0).contiguous().to(device);
  };
  const at::Tensor d = Forward(prep(pred), prep(gt));
  const double v = d.item<double>();
  WSNERF_USER_CHECK(std::isfinite(v), "lpips: non-finite result (non-finite pixel values?)");
  return v;
}

}  // namespace wsnerf
