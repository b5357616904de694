#pragma once
// The WS-NeRF controller's building blocks (SPEC 6; paper III-B to III-D), each a small module
// or a pure function so that every equation is tested on its own. The Mamba memory and the gate
// are in ws_nerf/mamba.h and ws_nerf/temporal_memory.h, DINOv2 in networks/dinov2.h, damping in
// ws_nerf/damping.h; the hooks that run a control step assemble these parts.
//
// Layout: images are [N,C,h,w] (networks); the trainer's patches are [P,s,s,C]
// (PatchesToImages/ImagesToPatches convert). D is the 2D deblurred estimate, S the sharp render;
// both enter the controller as constants (they are detached here), so the only gradients are
// those of the controller's own parameters (no gradient flows from the radiance-field loss
// into the controller, nor from the controller into the field).

#include <ATen/ATen.h>
#include <torch/nn/module.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/linear.h>

#include <vector>

namespace wsnerf {

// Index of the conservative expert E1 = D (SPEC 6 "Experts").
constexpr int kConservativeExpert = 0;

// [P,h,w,C] <-> [P,C,h,w] (contiguous copies).
at::Tensor PatchesToImages(const at::Tensor& patches);
at::Tensor ImagesToPatches(const at::Tensor& images);

// ---- Observer, physical stream (SPEC 6 "World-state observer", paper eq. F_phys) ----

// Luma of sRGB images [N,3,h,w] -> [N,1,h,w] with the Rec.601 weights (0.299, 0.587, 0.114) on
// the gamma-encoded values: the weights of OpenCV's and MATLAB's rgb2gray, i.e. the gray image
// on which Sobel and Laplacian edges are conventionally measured.
at::Tensor Luminance(const at::Tensor& images);
// |Sobel| = sqrt(Gx^2 + Gy^2) with the unnormalised 3x3 kernels of cv::Sobel (a unit step
// gives 4), and the 4-neighbour Laplacian [0 1 0; 1 -4 1; 0 1 0] (cv::Laplacian, ksize 1).
// [N,1,h,w] -> [N,1,h,w], replicate border: the border adds no edge of its own (a constant
// extension has zero derivatives) and the map keeps the input's size, as the mask target needs.
at::Tensor SobelMagnitude(const at::Tensor& gray);
at::Tensor Laplacian(const at::Tensor& gray);

struct PhysicalStreamOptions {
  // Output channels of the first and second 3x3 stride-2 convolution of E_grad and E_lap
  // (SPEC 6: 16 and 32).
  int hidden_channels = 16;
  int out_channels = 32;

  void Check() const;
  // Length of F_phys: 2 (out_channels + 2) = 68 by default.
  int FeatureDim() const { return 2 * (out_channels + 2); }
};

struct PhysicalFeatures {
  at::Tensor features;    // [N,68] F_phys = [E_grad || mu_grad || sigma_grad || E_lap || mu_lap
                          // || sigma_lap]
  at::Tensor delta_grad;  // [N,1,h,w] | |Sobel(Y_D)| - |Sobel(Y_S)| | (no gradient)
  at::Tensor delta_lap;   // [N,1,h,w] |Lap(Y_D) - Lap(Y_S)| (no gradient)
};

class PhysicalStream : public torch::nn::Module {
 public:
  explicit PhysicalStream(const PhysicalStreamOptions& options = {});

  // d, s: [N,3,h,w] sRGB in [0,1] (any h, w >= 1). mu and sigma are each map's mean and
  // population standard deviation over its pixels; E_* are conv 3x3 s2 pad 1, ReLU, conv 3x3 s2
  // pad 1, ReLU, global mean.
  PhysicalFeatures Forward(const at::Tensor& d, const at::Tensor& s);

  const PhysicalStreamOptions& options() const { return options_; }

 private:
  PhysicalStreamOptions options_;
  torch::nn::Conv2d grad_conv1_{nullptr}, grad_conv2_{nullptr};
  torch::nn::Conv2d lap_conv1_{nullptr}, lap_conv2_{nullptr};
};

// ---- Observer, semantic stream and the observation MLP ----

// delta_sem = [ |mean_t patch_d - mean_t patch_s| (C) || 1 - cos(cls_d, cls_s) (1) ] -> [N,C+1]
// (C = 384 for ViT-S/14). cls_*: [N,C]; patches_*: [N,T,C] DINOv2 patch tokens (T may differ
// between D and S only if the crops do; normally equal). The cosine uses eps 1e-8 on the norms.
at::Tensor SemanticDelta(const at::Tensor& cls_d, const at::Tensor& cls_s,
                         const at::Tensor& patches_d, const at::Tensor& patches_s);

// The input of the no-world-state ablation: [MSE(D,S), log(MSE(D,S) + 1e-8)] per sample,
// d, s [N,3,h,w] -> [N,2] (no gradient).
at::Tensor MseObservation(const at::Tensor& d, const at::Tensor& s);

struct ObserverMlpOptions {
  // Input width: 385 (semantic) + 68 (physical) = 453 for ws-nerf; 2 for no-world-state.
  int in_dim = 453;
  // The shared hidden layer (paper: 64 channels), ReLU.
  int hidden_dim = 64;
  // Observation size d (the Mamba d_model, 128).
  int out_dim = 128;

  void Check() const;
};

// O_t = Linear(hidden -> out)(ReLU(Linear(in -> hidden)(x))), [N,in] -> [N,out]; no output
// activation (the Mamba block's input projection follows).
class ObserverMlp : public torch::nn::Module {
 public:
  explicit ObserverMlp(const ObserverMlpOptions& options = {});
  at::Tensor Forward(const at::Tensor& x);
  const ObserverMlpOptions& options() const { return options_; }

 private:
  ObserverMlpOptions options_;
  torch::nn::Linear fc1_{nullptr}, fc2_{nullptr};
};

// ---- Heads (SPEC 6 "Heads") ----

struct ControllerHeadsOptions {
  // Width of the coherent state H_t.
  int dim = 128;
  // Number of experts K (3; 1 for no-fusion).
  int num_experts = 3;
  // Softmax temperature tau of the routing: 1 is the plain softmax; tau -> 0 approaches the
  // one-hot of the largest logit, large tau the uniform distribution.
  double temperature = 1.0;

  void Check() const;
};

class ControllerHeads : public torch::nn::Module {
 public:
  explicit ControllerHeads(const ControllerHeadsOptions& options = {});
  // h: [B,dim]. W = softmax(W_r h / tau) -> [B,K] (rows sum to 1).
  at::Tensor Route(const at::Tensor& h);
  // W_r h (before the temperature) -> [B,K].
  at::Tensor RouteLogits(const at::Tensor& h);
  // C = sigmoid(w_c . h + b_c) -> [B].
  at::Tensor Confidence(const at::Tensor& h);
  // offset = 0.5 tanh(w_o . h) (no bias), in (-0.5, 0.5), added to the mask logits -> [B].
  at::Tensor Offset(const at::Tensor& h);
  const ControllerHeadsOptions& options() const { return options_; }

 private:
  void CheckState(const at::Tensor& h) const;

  ControllerHeadsOptions options_;
  torch::nn::Linear route_{nullptr}, confidence_{nullptr}, offset_{nullptr};
};

// ---- Experts, texture mask, guide (SPEC 6 "Experts", "Texture mask", "Guide") ----

// Gaussian low-pass of [N,C,h,w]: separable kernel of 2 ceil(3 sigma) + 1 taps (cv::GaussianBlur's
// weights), replicate border (works for any size, even a kernel wider than a 16-pixel patch, and
// does not mirror edge structure back into the patch as reflection would).
at::Tensor GaussianLowpass(const at::Tensor& images, double sigma);

// [K,N,3,h,w] with E1 = D, E2 = S, E3 = clamp(lowpass(S) + D - lowpass(D), 0, 1) (the 3D
// structure with the 2D detail; clamped because the guide is an sRGB target of a render in
// [0,1]); num_experts <= 3 keeps the first ones (1: the no-fusion ablation's D only).
at::Tensor MakeExperts(const at::Tensor& d, const at::Tensor& s, double sigma,
                       int num_experts = 3);

struct TextureMaskOptions {
  // Channels of the hidden 3x3 convolution (SPEC 6: 6 -> 16 -> 1).
  int hidden_channels = 16;

  void Check() const;
};

class TextureMaskNet : public torch::nn::Module {
 public:
  explicit TextureMaskNet(const TextureMaskOptions& options = {});
  // Conv3x3(6->16, pad 1), ReLU, Conv3x3(16->1, pad 1) on [D, S] -> [N,1,h,w] logits.
  at::Tensor Logits(const at::Tensor& d, const at::Tensor& s);
  // M = sigmoid(logits + offset); offset: one value (broadcast) or [N] (one per image).
  at::Tensor Forward(const at::Tensor& d, const at::Tensor& s, const at::Tensor& offset);

 private:
  TextureMaskOptions options_;
  torch::nn::Conv2d conv1_{nullptr}, conv2_{nullptr};
};

// I_guide = sum_k W_k [M * E_k + (1 - M) * D] (the paper's equation, term by term).
// weights: K values ([K] or [1,K]); mask [N,1,h,w]; experts [K,N,3,h,w]; d [N,3,h,w].
at::Tensor ComposeGuide(const at::Tensor& weights, const at::Tensor& mask,
                        const at::Tensor& experts, const at::Tensor& d);

struct PatchGuide {
  at::Tensor guide;  // [P,s,s,3]
  at::Tensor mask;   // [P,s,s,1]
};

// The same on the trainer's patches: d, s [P,s,s,3]; experts (low-pass inside each patch, see
// GaussianLowpass), mask and guide for K = weights.numel() experts.
PatchGuide GuideForPatches(TextureMaskNet& mask_net, const at::Tensor& weights,
                           const at::Tensor& offset, const at::Tensor& d_patches,
                           const at::Tensor& s_patches, double sigma);

// ---- Online pseudo-supervised update (SPEC 6, our reading) ----

struct OnlineUpdateOptions {
  // Confidence step on a non-negative reward: c* = min(1, C_prev + eta_up). Small against kappa
  // so that trust is regained slowly (10 good control steps from 0.5 to 1) and lost fast.
  double eta_up = 0.05;
  // Confidence factor on a negative reward: c* = kappa C_prev (SPEC: 0.5, rapid decay).
  double kappa = 0.5;
  // Step of the routing target toward the current argmax (reward >= 0) or the conservative
  // expert (reward < 0): W* = (1 - rho) W_prev + rho onehot. 0.1: ten control steps move W about
  // two thirds of the way (1 - 0.9^10), so one noisy reward cannot flip the routing.
  double rho = 0.1;
  // lambda_m, weight of the mask BCE; 1 because the three terms are all cross-entropies of
  // the same order (ln 2 at chance).
  double mask_weight = 1.0;
  // Index of the conservative expert.
  int conservative_index = kConservativeExpert;

  void Check() const;
};

// c* = min(1, c_prev + eta_up) if reward >= 0, else kappa c_prev.
double ConfidenceTarget(double reward, double c_prev, double eta_up, double kappa);
// W* = (1 - rho) w_prev + rho onehot(argmax w_prev) if reward >= 0 (ties: the lowest index),
// else (1 - rho) w_prev + rho onehot(conservative_index). w_prev: [K] or [1,K]; detached.
at::Tensor RoutingTarget(double reward, const at::Tensor& w_prev, double rho,
                         int conservative_index);
// M* = exp(-delta_grad / mean(delta_grad)), the mean taken per image over its pixels;
// delta_grad [N,1,h,w] -> same, detached. An image whose delta_grad is all zero (2D and 3D edges
// agree everywhere) gets M* = 1, the limit of the formula.
at::Tensor MaskTarget(const at::Tensor& delta_grad);

struct ControllerLossTerms {
  at::Tensor total;       // confidence + routing + lambda_m * mask
  at::Tensor confidence;  // BCE(C_t, c*), mean over the batch
  at::Tensor routing;     // KL(W* || W_t) = sum_k W*_k (log W*_k - log W_k), mean over rows
  at::Tensor mask;        // BCE(M, M*), mean over pixels (unweighted)
};

// Targets are detached. c_t, c_star: same shape ([B] or [1]); w_t, w_star: [..,K];
// mask, mask_star: same shape. log W is taken of W clamped at 1e-30 (a saturated softmax).
ControllerLossTerms ControllerLoss(const at::Tensor& c_t, const at::Tensor& c_star,
                                   const at::Tensor& w_t, const at::Tensor& w_star,
                                   const at::Tensor& mask, const at::Tensor& mask_star,
                                   double lambda_m);

}  // namespace wsnerf
