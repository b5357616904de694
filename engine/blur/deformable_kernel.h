#pragma once
// Deblur-NeRF's Deformable Sparse Kernel (DSK; Ma et al., CVPR 2022; official code
// limacv/Deblur-NeRF, NeRF.py DSKnet). Per training view a learned view embedding and K canonical
// kernel points; a small MLP over [the canonical point's positional encoding, the view embedding,
// the positional encoding of the pixel coordinate] predicts for each of the K points a 2D offset
// of the ray's pixel position, a 2D offset of the ray's origin (in the camera's x-y plane, the
// direction compensated so that the ray still passes through the offset pixel at unit depth, as
// the official code) and a logit; the weights are the softmax of the logits over the K points.
// The blurry pixel is the weighted sum of the K rays' renders in LINEAR radiance (the official
// code sums the linear colours and tone-maps afterwards; the engine then encodes to sRGB, as for
// BAD-NeRF's mean over virtual cameras, blur_formation.h). At test time the sharp view is the
// render of the unmodified ray: the kernel is a training-only model of the blur.
//
// Point 0 is the reference point. The official code pulls it towards the original ray with the
// alignment loss mean|pixel offset_0| + 10 mean|origin offset_0| (weight 0.1 until 90% of
// training). Our default anchors it exactly (its offsets are 0, so the kernel always contains the
// original ray and the sharp estimate of a training view is its render); the alignment loss is
// then identically 0, and `anchor_first_point = false` gives the official soft form.
//
// Rays of the K points of a pixel are consecutive (ray r, point k at row r * K + k), the layout
// of the virtual cameras (blur_formation.h), so the renderer's shared random background applies.

#include <ATen/ATen.h>
#include <torch/nn/module.h>
#include <torch/nn/modules/linear.h>

#include <cstdint>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/enum_names.h"
#include "engine/blur/blur_formation.h"
#include "engine/field/patch_sampler.h"

namespace wsnerf {

// Which learned blur kernel over the rays of a pixel the trainer uses (trainer.blur_kernel).
enum class BlurKernel {
  kNone,              // "none": one ray per pixel (or BAD-NeRF's trajectory with blur_model)
  kDeformableSparse,  // "dsk": Deblur-NeRF's deformable sparse kernel
};
WSNERF_ENUM_NAMES(BlurKernel, {{BlurKernel::kNone, "none"}, {BlurKernel::kDeformableSparse, "dsk"}})
// "none" | "dsk"; anything else throws UserError naming `context` and the valid values.
BlurKernel ParseBlurKernel(const std::string& name, const std::string& context = "trainer.blur_kernel");
std::string BlurKernelName(BlurKernel kernel);

struct DeformableKernelOptions {
  // Sparse points per kernel (kernel_ptnum; 5 in the paper).
  int num_points = 5;
  // Length of the per-view embedding (kernel_img_embed), initialised to 0.
  int view_embedding = 32;
  // Positional-encoding frequencies 2^0..2^(n-1) of the canonical point (kernel_rand_embed) and
  // of the pixel coordinate (kernel_spatial_embed); 0 = not an input.
  int point_frequencies = 2;
  int pixel_frequencies = 2;
  // MLP: hidden layers before the shortcut and their width (kernel_num_hidden, kernel_num_wide);
  // the input is concatenated to the last hidden layer's output (kernel_shortcut), followed by
  // one more hidden layer and the output layer (2 origin + 2 pixel offsets + 1 logit per point).
  int hidden_layers = 4;
  int hidden_width = 64;
  // Half window (pixels) bounding the canonical points: tanh(c) * window (kernel_hwindow).
  double window = 10.0;
  // Standard deviation of the canonical points' parameters c at start (kernel_pattern_init_radius).
  double init_radius = 0.1;
  // Standard deviation (pixels) of the Gaussian jitter of the canonical points in training
  // (kernel_random_hwindow, "input" mode); 0 = off.
  double jitter = 0.15;
  // The MLP's origin outputs are scaled by this (camera-frame units; the official 0.01).
  double origin_scale = 0.01;
  // Point 0 exactly at the original ray (offsets 0). false: free, pulled by the alignment loss.
  bool anchor_first_point = true;
  // Weight of the alignment loss on point 0 (kernel_align_weight) and the fraction of training
  // it is applied for (align_end_iter / N_iters = 180k / 200k). Zero when anchored.
  double align_weight = 0.1;
  double align_end_fraction = 0.9;
  // Fraction of training with plain rays before the kernel starts (kernel_start_iter / N_iters =
  // 1200 / 200k).
  double start_fraction = 0.006;

  void Check() const;
};

// The kernel of a batch of pixels (N pixels, K points).
struct KernelOutput {
  at::Tensor pixel_offsets;   // [N,K,2] offset of the ray's pixel position (pixels)
  at::Tensor origin_offsets;  // [N,K,2] offset of the ray's origin (camera x, y)
  at::Tensor weights;         // [N,K] softmax weights (sum 1 over K)
  at::Tensor align;           // scalar: mean|pixel_offsets_0| + 10 mean|origin_offsets_0|
  int64_t NumPoints() const { return weights.size(1); }
};

// NeRF positional encoding [x, sin(2^0 x), cos(2^0 x), ..., sin(2^(n-1) x), cos(2^(n-1) x)] of
// [..., D] -> [..., D (1 + 2 n)] (n = 0: x itself).
at::Tensor PositionalEncoding(const at::Tensor& x, int frequencies);

class DeformableKernel : public torch::nn::Module {
 public:
  // Parameters drawn from their own generator seeded with `seed` (the field's draws are not
  // shifted): canonical points N(0, init_radius^2), Xavier-normal weights, zero biases and zero
  // view embeddings (as the official code).
  DeformableKernel(int num_views, const DeformableKernelOptions& options, uint64_t seed);

  // Kernel of pixels of views `slots` (int64 [N]) at pixel coordinates `pixels` [N,2] of images
  // `image_sizes` [N,2] (width, height). `jitter`: add the training jitter to the canonical
  // points (draws from the default generator).
  KernelOutput Forward(const at::Tensor& slots, const at::Tensor& pixels,
                       const at::Tensor& image_sizes, bool jitter) const;
  // The kernel of a patch batch (per-ray slots and image sizes from the batch and cameras).
  KernelOutput ForBatch(const PatchBatch& batch, const TrainingCameras& cameras, bool jitter) const;

  const DeformableKernelOptions& options() const { return options_; }
  // Parameter groups: all of them (one optimizer group; the official code has one rate).
  std::vector<at::Tensor> Parameters() const { return parameters(); }
  // Canonical point parameters [V,K,2] (before tanh * window) and view embeddings [V,E].
  const at::Tensor& canonical() const { return canonical_; }
  const at::Tensor& view_embeddings() const { return view_embeddings_; }
  int num_views() const { return num_views_; }

 private:
  DeformableKernelOptions options_;
  int num_views_ = 0;
  at::Tensor canonical_;
  at::Tensor view_embeddings_;
  std::vector<torch::nn::Linear> trunk_;  // hidden_layers layers, ReLU
  torch::nn::Linear head_hidden_{nullptr};  // [input, trunk output] -> hidden, ReLU
  torch::nn::Linear head_out_{nullptr};     // hidden -> 5
};

// Rays of the K points of every batch pixel (ray-major: ray r, point k at row r * K + k). For
// pixel p with camera-frame direction d(p) (distortion undone), pixel offset (du, dv) and origin
// offset (tx, ty): origin = R (tx, ty, 0) + t, direction = R (d(p) + (du / fx, dv / fy, 0) -
// (tx, ty, 0)) (the pixel offset is added in the undistorted plane: exact for pinhole cameras,
// first order with distortion). Gradients flow into the offsets.
Rays KernelBatchRays(const PatchBatch& batch, const TrainingCameras& cameras,
                     const KernelOutput& kernel);

// a's pixels, then b's; align becomes the mean over both (as one ForBatch over all of them).
KernelOutput ConcatKernelOutputs(const KernelOutput& a, const KernelOutput& b);

// [N*K,3] ray-major linear renders and weights [N,K] -> [N,3] weighted sum over the K points.
at::Tensor WeightedOverPoints(const at::Tensor& linear, const at::Tensor& weights);

}  // namespace wsnerf
