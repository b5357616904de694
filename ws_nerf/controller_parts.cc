#include "ws_nerf/controller_parts.h"

#include <cmath>

#include "core/error.h"
#include "core/gaussian_window.h"

namespace wsnerf {
namespace {

void CheckImages(const at::Tensor& x, int64_t channels, const char* what) {
  WSNERF_CHECK(x.defined() && x.dim() == 4 && x.size(1) == channels, what, ": expected [N,",
               channels, ",h,w], got ", x.defined() ? x.sizes() : at::IntArrayRef{});
}

// 3x3 filter with replicate border: [N,1,h,w] -> [N,1,h,w].
at::Tensor Filter3x3(const at::Tensor& gray, const std::vector<double>& k) {
  const at::Tensor kernel =
      at::tensor(k, at::TensorOptions().dtype(at::kDouble)).to(gray.options()).view({1, 1, 3, 3});
  return at::conv2d(at::replication_pad2d(gray, {1, 1, 1, 1}), kernel);
}

torch::nn::Conv2d Conv3x3(int64_t in, int64_t out, int64_t stride) {
  return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 3).stride(stride).padding(1));
}

// conv s2, ReLU, conv s2, ReLU, global mean: [N,1,h,w] -> [N,out].
at::Tensor Encode(torch::nn::Conv2d& c1, torch::nn::Conv2d& c2, const at::Tensor& x) {
  return at::relu(c2->forward(at::relu(c1->forward(x)))).mean({2, 3});
}

// Per-image mean and population standard deviation of [N,1,h,w] -> two [N,1].
std::pair<at::Tensor, at::Tensor> MapStatistics(const at::Tensor& map) {
  const at::Tensor flat = map.flatten(1);
  const at::Tensor mean = flat.mean(1, true);
  return {mean, (flat - mean).square().mean(1, true).sqrt()};
}

at::Tensor Onehot(int64_t k, int64_t index, const at::TensorOptions& options) {
  at::Tensor e = at::zeros({k}, options);
  e[index] = 1.0;
  return e;
}

}  // namespace

at::Tensor PatchesToImages(const at::Tensor& patches) {
  WSNERF_CHECK(patches.dim() == 4, "PatchesToImages: expected [P,h,w,C], got ", patches.sizes());
  return patches.permute({0, 3, 1, 2}).contiguous();
}

at::Tensor ImagesToPatches(const at::Tensor& images) {
  WSNERF_CHECK(images.dim() == 4, "ImagesToPatches: expected [P,C,h,w], got ", images.sizes());
  return images.permute({0, 2, 3, 1}).contiguous();
}

// ---- physical stream ----

at::Tensor Luminance(const at::Tensor& images) {
  CheckImages(images, 3, "Luminance");
  return 0.299 * images.slice(1, 0, 1) + 0.587 * images.slice(1, 1, 2) +
         0.114 * images.slice(1, 2, 3);
}

at::Tensor SobelMagnitude(const at::Tensor& gray) {
  CheckImages(gray, 1, "SobelMagnitude");
  const at::Tensor gx = Filter3x3(gray, {-1, 0, 1, -2, 0, 2, -1, 0, 1});
  const at::Tensor gy = Filter3x3(gray, {-1, -2, -1, 0, 0, 0, 1, 2, 1});
  return at::sqrt(gx * gx + gy * gy);
}

at::Tensor Laplacian(const at::Tensor& gray) {
  CheckImages(gray, 1, "Laplacian");
  return Filter3x3(gray, {0, 1, 0, 1, -4, 1, 0, 1, 0});
}

void PhysicalStreamOptions::Check() const {
  WSNERF_USER_CHECK(hidden_channels >= 1 && hidden_channels <= 1024,
                    "physical_stream.hidden_channels must be in [1, 1024], got ", hidden_channels);
  WSNERF_USER_CHECK(out_channels >= 1 && out_channels <= 1024,
                    "physical_stream.out_channels must be in [1, 1024], got ", out_channels);
}

PhysicalStream::PhysicalStream(const PhysicalStreamOptions& options) : options_(options) {
  options_.Check();
  grad_conv1_ = register_module("grad_conv1", Conv3x3(1, options_.hidden_channels, 2));
  grad_conv2_ = register_module("grad_conv2",
                                Conv3x3(options_.hidden_channels, options_.out_channels, 2));
  lap_conv1_ = register_module("lap_conv1", Conv3x3(1, options_.hidden_channels, 2));
  lap_conv2_ = register_module("lap_conv2",
                               Conv3x3(options_.hidden_channels, options_.out_channels, 2));
}

PhysicalFeatures PhysicalStream::Forward(const at::Tensor& d, const at::Tensor& s) {
  CheckImages(d, 3, "PhysicalStream D");
  WSNERF_CHECK(d.sizes() == s.sizes(), "PhysicalStream: D ", d.sizes(), " and S ", s.sizes(),
               " differ");
  PhysicalFeatures out;
  {
    // The residual maps are inputs of the controller, not functions of its parameters.
    at::NoGradGuard no_grad;
    const at::Tensor yd = Luminance(d.detach());
    const at::Tensor ys = Luminance(s.detach());
    out.delta_grad = (SobelMagnitude(yd) - SobelMagnitude(ys)).abs();
    out.delta_lap = (Laplacian(yd) - Laplacian(ys)).abs();
  }
  const auto [mu_grad, sigma_grad] = MapStatistics(out.delta_grad);
  const auto [mu_lap, sigma_lap] = MapStatistics(out.delta_lap);
  out.features = at::cat({Encode(grad_conv1_, grad_conv2_, out.delta_grad), mu_grad, sigma_grad,
                          Encode(lap_conv1_, lap_conv2_, out.delta_lap), mu_lap, sigma_lap},
                         1);
  return out;
}

// ---- semantic stream, observer MLP ----

at::Tensor SemanticDelta(const at::Tensor& cls_d, const at::Tensor& cls_s,
                         const at::Tensor& patches_d, const at::Tensor& patches_s) {
  WSNERF_CHECK(cls_d.dim() == 2 && cls_d.sizes() == cls_s.sizes(),
               "SemanticDelta: CLS tokens must be [N,C] of equal shape, got ", cls_d.sizes(),
               " and ", cls_s.sizes());
  WSNERF_CHECK(patches_d.dim() == 3 && patches_s.dim() == 3 &&
                   patches_d.size(0) == cls_d.size(0) && patches_s.size(0) == cls_d.size(0) &&
                   patches_d.size(2) == cls_d.size(1) && patches_s.size(2) == cls_d.size(1),
               "SemanticDelta: patch tokens must be [N,T,C] matching the CLS tokens, got ",
               patches_d.sizes(), " and ", patches_s.sizes());
  const at::Tensor mean_delta = (patches_d.mean(1) - patches_s.mean(1)).abs();
  const at::Tensor cos_distance = 1.0 - at::cosine_similarity(cls_d, cls_s, 1, 1e-8);
  return at::cat({mean_delta, cos_distance.unsqueeze(1)}, 1);
}

at::Tensor MseObservation(const at::Tensor& d, const at::Tensor& s) {
  WSNERF_CHECK(d.dim() >= 2 && d.sizes() == s.sizes(), "MseObservation: shapes ", d.sizes(),
               " and ", s.sizes());
  at::NoGradGuard no_grad;
  const at::Tensor mse = (d.detach() - s.detach()).square().flatten(1).mean(1, true);
  return at::cat({mse, at::log(mse + 1e-8)}, 1);
}

void ObserverMlpOptions::Check() const {
  WSNERF_USER_CHECK(in_dim >= 1 && in_dim <= 65536, "observer.in_dim must be in [1, 65536], got ",
                    in_dim);
  WSNERF_USER_CHECK(hidden_dim >= 1 && hidden_dim <= 4096,
                    "observer.hidden_dim must be in [1, 4096], got ", hidden_dim);
  WSNERF_USER_CHECK(out_dim >= 1 && out_dim <= 4096, "observer.out_dim must be in [1, 4096], got ",
                    out_dim);
}

ObserverMlp::ObserverMlp(const ObserverMlpOptions& options) : options_(options) {
  options_.Check();
  fc1_ = register_module("fc1", torch::nn::Linear(options_.in_dim, options_.hidden_dim));
  fc2_ = register_module("fc2", torch::nn::Linear(options_.hidden_dim, options_.out_dim));
}

at::Tensor ObserverMlp::Forward(const at::Tensor& x) {
  WSNERF_CHECK(x.dim() == 2 && x.size(1) == options_.in_dim, "ObserverMlp: expected [N,",
               options_.in_dim, "], got ", x.sizes());
  return fc2_->forward(at::relu(fc1_->forward(x)));
}

// ---- heads ----

void ControllerHeadsOptions::Check() const {
  WSNERF_USER_CHECK(dim >= 1 && dim <= 4096, "heads.dim must be in [1, 4096], got ", dim);
  WSNERF_USER_CHECK(num_experts >= 1 && num_experts <= 3, "heads.num_experts must be in [1, 3], got ",
                    num_experts);
  WSNERF_USER_CHECK(std::isfinite(temperature) && temperature > 0,
                    "heads.temperature must be positive, got ", temperature);
}

ControllerHeads::ControllerHeads(const ControllerHeadsOptions& options) : options_(options) {
  options_.Check();
  route_ = register_module(
      "route", torch::nn::Linear(torch::nn::LinearOptions(options_.dim, options_.num_experts)
                                     .bias(false)));
  confidence_ = register_module("confidence", torch::nn::Linear(options_.dim, 1));
  offset_ = register_module(
      "offset", torch::nn::Linear(torch::nn::LinearOptions(options_.dim, 1).bias(false)));
}

void ControllerHeads::CheckState(const at::Tensor& h) const {
  WSNERF_CHECK(h.dim() == 2 && h.size(1) == options_.dim, "ControllerHeads: expected [B,",
               options_.dim, "], got ", h.sizes());
}

at::Tensor ControllerHeads::RouteLogits(const at::Tensor& h) {
  CheckState(h);
  return route_->forward(h);
}

at::Tensor ControllerHeads::Route(const at::Tensor& h) {
  return at::softmax(RouteLogits(h) / options_.temperature, 1);
}

at::Tensor ControllerHeads::Confidence(const at::Tensor& h) {
  CheckState(h);
  return at::sigmoid(confidence_->forward(h)).squeeze(1);
}

at::Tensor ControllerHeads::Offset(const at::Tensor& h) {
  CheckState(h);
  return 0.5 * at::tanh(offset_->forward(h)).squeeze(1);
}

// ---- experts, mask, guide ----

at::Tensor GaussianLowpass(const at::Tensor& images, double sigma) {
  WSNERF_CHECK(images.dim() == 4, "GaussianLowpass: expected [N,C,h,w], got ", images.sizes());
  WSNERF_USER_CHECK(std::isfinite(sigma) && sigma > 0, "expert low-pass sigma must be positive, got ",
                    sigma);
  const int64_t r = static_cast<int64_t>(std::ceil(3.0 * sigma));
  const int64_t n = images.size(0), c = images.size(1), h = images.size(2), w = images.size(3);
  const int64_t taps = 2 * r + 1;
  const at::Tensor g =
      at::tensor(GaussianWindow1d(static_cast<int>(taps), sigma), at::kDouble).to(images.options());
  at::Tensor y = images.reshape({n * c, 1, h, w});
  // Replicate padding repeats the edge pixel however far the kernel reaches.
  y = at::conv2d(at::replication_pad2d(y, {0, 0, r, r}), g.view({1, 1, taps, 1}));
  y = at::conv2d(at::replication_pad2d(y, {r, r, 0, 0}), g.view({1, 1, 1, taps}));
  return y.reshape({n, c, h, w});
}

at::Tensor MakeExperts(const at::Tensor& d, const at::Tensor& s, double sigma, int num_experts) {
  CheckImages(d, 3, "MakeExperts D");
  WSNERF_CHECK(d.sizes() == s.sizes(), "MakeExperts: D ", d.sizes(), " and S ", s.sizes(),
               " differ");
  WSNERF_USER_CHECK(num_experts >= 1 && num_experts <= 3, "num_experts must be in [1, 3], got ",
                    num_experts);
  std::vector<at::Tensor> experts = {d, s};
  if (num_experts == 3) {
    experts.push_back(at::clamp(GaussianLowpass(s, sigma) + d - GaussianLowpass(d, sigma), 0.0, 1.0));
  }
  experts.resize(num_experts);
  return at::stack(experts, 0);
}

void TextureMaskOptions::Check() const {
  WSNERF_USER_CHECK(hidden_channels >= 1 && hidden_channels <= 1024,
                    "texture_mask.hidden_channels must be in [1, 1024], got ", hidden_channels);
}

TextureMaskNet::TextureMaskNet(const TextureMaskOptions& options) : options_(options) {
  options_.Check();
  conv1_ = register_module("conv1", Conv3x3(6, options_.hidden_channels, 1));
  conv2_ = register_module("conv2", Conv3x3(options_.hidden_channels, 1, 1));
}

at::Tensor TextureMaskNet::Logits(const at::Tensor& d, const at::Tensor& s) {
  CheckImages(d, 3, "TextureMaskNet D");
  WSNERF_CHECK(d.sizes() == s.sizes(), "TextureMaskNet: D ", d.sizes(), " and S ", s.sizes(),
               " differ");
  return conv2_->forward(at::relu(conv1_->forward(at::cat({d.detach(), s.detach()}, 1))));
}

at::Tensor TextureMaskNet::Forward(const at::Tensor& d, const at::Tensor& s,
                                   const at::Tensor& offset) {
  const at::Tensor logits = Logits(d, s);
  at::Tensor o = offset;
  if (o.numel() == 1) {
    o = o.reshape({});
  } else {
    WSNERF_CHECK(o.numel() == d.size(0), "TextureMaskNet: offset must have 1 or N = ", d.size(0),
                 " values, got ", o.sizes());
    o = o.reshape({d.size(0), 1, 1, 1});
  }
  return at::sigmoid(logits + o);
}

at::Tensor ComposeGuide(const at::Tensor& weights, const at::Tensor& mask,
                        const at::Tensor& experts, const at::Tensor& d) {
  CheckImages(d, 3, "ComposeGuide D");
  WSNERF_CHECK(experts.dim() == 5 && experts.sizes().slice(1) == d.sizes(),
               "ComposeGuide: experts must be [K,", d.sizes(), "], got ", experts.sizes());
  const int64_t k = experts.size(0);
  WSNERF_CHECK(weights.numel() == k, "ComposeGuide: ", k, " experts but ", weights.numel(),
               " weights");
  WSNERF_CHECK(mask.dim() == 4 && mask.size(0) == d.size(0) && mask.size(1) == 1 &&
                   mask.size(2) == d.size(2) && mask.size(3) == d.size(3),
               "ComposeGuide: mask must be [N,1,h,w], got ", mask.sizes());
  const at::Tensor w = weights.reshape({k, 1, 1, 1, 1});
  return (w * (mask.unsqueeze(0) * experts + (1.0 - mask).unsqueeze(0) * d.unsqueeze(0))).sum(0);
}

PatchGuide GuideForPatches(TextureMaskNet& mask_net, const at::Tensor& weights,
                           const at::Tensor& offset, const at::Tensor& d_patches,
                           const at::Tensor& s_patches, double sigma) {
  const at::Tensor d = PatchesToImages(d_patches);
  const at::Tensor s = PatchesToImages(s_patches);
  const at::Tensor experts = MakeExperts(d, s, sigma, static_cast<int>(weights.numel()));
  const at::Tensor mask = mask_net.Forward(d, s, offset);
  PatchGuide out;
  out.guide = ImagesToPatches(ComposeGuide(weights, mask, experts, d));
  out.mask = ImagesToPatches(mask);
  return out;
}

// ---- online update ----

void OnlineUpdateOptions::Check() const {
  WSNERF_USER_CHECK(eta_up >= 0 && eta_up <= 1, "online_update.eta_up must be in [0, 1], got ",
                    eta_up);
  WSNERF_USER_CHECK(kappa >= 0 && kappa <= 1, "online_update.kappa must be in [0, 1], got ", kappa);
  WSNERF_USER_CHECK(rho >= 0 && rho <= 1, "online_update.rho must be in [0, 1], got ", rho);
  WSNERF_USER_CHECK(std::isfinite(mask_weight) && mask_weight >= 0,
                    "online_update.mask_weight must be non-negative, got ", mask_weight);
  WSNERF_USER_CHECK(conservative_index >= 0 && conservative_index < 3,
                    "online_update.conservative_index must be in [0, 3), got ",
                    conservative_index);
}

double ConfidenceTarget(double reward, double c_prev, double eta_up, double kappa) {
  WSNERF_CHECK(std::isfinite(reward), "ConfidenceTarget: non-finite reward");
  if (reward >= 0) return std::min(1.0, c_prev + eta_up);
  return kappa * c_prev;
}

at::Tensor RoutingTarget(double reward, const at::Tensor& w_prev, double rho,
                         int conservative_index) {
  WSNERF_CHECK(std::isfinite(reward), "RoutingTarget: non-finite reward");
  const at::Tensor w = w_prev.detach().reshape({-1}).to(at::kDouble).contiguous();
  const int64_t k = w.numel();
  WSNERF_CHECK(conservative_index >= 0 && conservative_index < k, "RoutingTarget: conservative ",
               "index ", conservative_index, " outside ", k, " experts");
  int64_t index = conservative_index;
  if (reward >= 0) {
    // The first maximum, explicitly, so that ties resolve the same on every build.
    const double* v = w.data_ptr<double>();
    index = 0;
    for (int64_t i = 1; i < k; ++i) {
      if (v[i] > v[index]) index = i;
    }
  }
  const at::Tensor target = (1.0 - rho) * w + rho * Onehot(k, index, w.options());
  return target.to(w_prev.scalar_type()).reshape(w_prev.sizes());
}

at::Tensor MaskTarget(const at::Tensor& delta_grad) {
  WSNERF_CHECK(delta_grad.dim() == 4 && delta_grad.size(1) == 1,
               "MaskTarget: expected [N,1,h,w], got ", delta_grad.sizes());
  at::NoGradGuard no_grad;
  const at::Tensor g = delta_grad.detach();
  // Where the mean is 0 every pixel is 0, and 0 / tiny = 0 gives exp(0) = 1.
  const at::Tensor mean = g.mean({1, 2, 3}, true).clamp_min(1e-30);
  return at::exp(-g / mean);
}

ControllerLossTerms ControllerLoss(const at::Tensor& c_t, const at::Tensor& c_star,
                                   const at::Tensor& w_t, const at::Tensor& w_star,
                                   const at::Tensor& mask, const at::Tensor& mask_star,
                                   double lambda_m) {
  WSNERF_CHECK(c_t.sizes() == c_star.sizes(), "ControllerLoss: C ", c_t.sizes(), " vs c* ",
               c_star.sizes());
  WSNERF_CHECK(w_t.sizes() == w_star.sizes(), "ControllerLoss: W ", w_t.sizes(), " vs W* ",
               w_star.sizes());
  WSNERF_CHECK(mask.sizes() == mask_star.sizes(), "ControllerLoss: M ", mask.sizes(), " vs M* ",
               mask_star.sizes());
  WSNERF_USER_CHECK(std::isfinite(lambda_m) && lambda_m >= 0,
                    "controller loss: lambda_m must be non-negative, got ", lambda_m);
  const at::Tensor ws = w_star.detach();
  ControllerLossTerms out;
  out.confidence = at::binary_cross_entropy(c_t, c_star.detach());
  // xlogy gives 0 log 0 = 0 for experts the target excludes.
  out.routing = (at::xlogy(ws, ws) - ws * at::log(w_t.clamp_min(1e-30))).sum(-1).mean();
  out.mask = at::binary_cross_entropy(mask, mask_star.detach());
  out.total = out.confidence + out.routing + lambda_m * out.mask;
  return out;
}

}  // namespace wsnerf
