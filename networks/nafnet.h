#pragma once
// NAFNet (Chen et al., ECCV 2022; megvii-research/NAFNet basicsr/models/archs/NAFNet_arch.py),
// the 2D executors of SPEC section 6: N0 (3 channels in: the blurry image) and the RF-guided Ng
// of DeepDeblurRF (6 channels in: [blurry, render]; the residual is added to the blurry
// channels only, basicsr_RF NAFNet_arch.py `ending(x) + inp[:, :3]`). Same modules, same
// parameter names and shapes as the official state dict, so official weights load unchanged
// (notes/architectures.md section 2):
//   intro.{weight,bias}                         3x3 conv, in_channels -> width
//   encoders.i.j.*  downs.i.{weight,bias}        NAFBlocks, then a 2x2 stride-2 conv c -> 2c
//   middle_blks.j.*
//   ups.i.0.weight                               1x1 conv c -> 2c (no bias), PixelShuffle(2)
//   decoders.i.j.*                               after adding the encoder skip (reverse order)
//   ending.{weight,bias}                         3x3 conv, width -> 3
// NAFBlock keys: norm1/norm2.{weight,bias} (LayerNorm2d), conv1..conv5.{weight,bias},
// sca.1.{weight,bias} (sca.0 is the parameter-free global average pool), beta, gamma [1,c,1,1].
// The input is zero-padded right/bottom to a multiple of 2^levels (F.pad) and the output
// cropped back; the residual uses the padded input, as the official forward does.
// TLC (NAFNetLocal, local_arch.py, used by the official GoPro and DeepDeblurRF configs) is the
// option tlc_train_size: the simplified channel attention pools over a (384 >> level)-pixel box
// (stride 1, integral image, replicate-padded back) instead of the whole feature map. It equals
// the global pool whenever the image fits the box (<= 384x384: every tiny/quick image and every
// 256 training crop), so it only changes results on larger images (paper preset, 600x400).

#include <ATen/ATen.h>
#include <torch/nn/module.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/conv.h>

#include <map>
#include <string>
#include <vector>

#include "core/json_config.h"

namespace wsnerf {

struct NafNetOptions {
  int in_channels = 3;    // 3: N0 (blurry image); 6: Ng ([blurry, render])
  int width = 32;         // channels of the first level (doubled per encoder level)
  int middle_blocks = 1;  // NAFBlocks at the lowest resolution
  std::vector<int> encoder_blocks = {1, 1, 1, 28};  // NAFBlocks per encoder level (GoPro)
  std::vector<int> decoder_blocks = {1, 1, 1, 1};   // per decoder level, as many as encoders
  // NAFNetLocal's training crop size (official: 256, base window 1.5x); 0 = plain NAFNet
  // (global average pooling at every size).
  int tlc_train_size = 0;
  void Check() const;
  // Multiple the input is padded to (2^levels).
  int64_t PadMultiple() const { return int64_t{1} << encoder_blocks.size(); }
  // TLC pooling box at `level` (0 = full resolution), 0 when TLC is off:
  // (train >> level) * int(1.5 train) / train, the size the official dry run fixes.
  int64_t TlcKernel(int level) const;
};

Json NafNetOptionsToJson(const NafNetOptions& options);
// Reads the keys present over `options`; unknown keys and wrong types throw UserError.
void ReadNafNetOptions(const Json& json, const std::string& context, NafNetOptions* options);

// Per-pixel layer normalization over the channels of NCHW input (biased variance, eps inside
// the square root): the official LayerNorm2d. Its hand-written backward
// (LayerNormFunction.backward) is exactly the analytic gradient of this forward, so we use
// ATen's layer_norm (native forward and backward) over channels-last views.
class LayerNorm2dImpl : public torch::nn::Module {
 public:
  explicit LayerNorm2dImpl(int64_t channels, double eps = 1e-6);
  at::Tensor forward(const at::Tensor& x);
  double eps() const { return eps_; }
  at::Tensor weight, bias;

 private:
  double eps_;
};
TORCH_MODULE(LayerNorm2d);

// Global average pool (tlc_kernel 0) or NAFNetLocal's AvgPool2d (fast_imp=False, auto_pad):
// NCHW -> [N,C,1,1], or [N,C,H,W] box means over min(H,k) x min(W,k) windows when the feature
// map is larger than k on either axis.
at::Tensor NafNetChannelPool(const at::Tensor& x, int64_t tlc_kernel);

// NAFBlock(c) with DW_Expand = FFN_Expand = 2 and no dropout (the GoPro configs).
class NafBlockImpl : public torch::nn::Module {
 public:
  explicit NafBlockImpl(int64_t channels, int64_t tlc_kernel = 0);
  at::Tensor forward(const at::Tensor& x);

 private:
  int64_t tlc_kernel_;
  LayerNorm2d norm1_{nullptr}, norm2_{nullptr};
  torch::nn::Conv2d conv1_{nullptr}, conv2_{nullptr}, conv3_{nullptr}, conv4_{nullptr},
      conv5_{nullptr};
  torch::nn::Sequential sca_{nullptr};   // [AdaptiveAvgPool2d(1), Conv2d]: keys sca.1.*
  torch::nn::Conv2d sca_conv_{nullptr};  // sca_[1]
  at::Tensor beta_, gamma_;
};
TORCH_MODULE(NafBlock);

class NafNetImpl : public torch::nn::Module {
 public:
  explicit NafNetImpl(const NafNetOptions& options);
  // [N,C,H,W] sRGB in [0,1] -> [N,3,H,W]: input channels 0..2 (the blurry image) + residual.
  at::Tensor forward(const at::Tensor& x);
  const NafNetOptions& options() const { return options_; }

 private:
  NafNetOptions options_;
  torch::nn::Conv2d intro_{nullptr}, ending_{nullptr};
  torch::nn::ModuleList encoders_{nullptr}, downs_{nullptr}, ups_{nullptr}, decoders_{nullptr};
  torch::nn::Sequential middle_blks_{nullptr};
  // Typed handles of the list entries (the lists carry the official names).
  std::vector<torch::nn::Sequential> encoder_seq_, up_seq_, decoder_seq_;
  std::vector<torch::nn::Conv2d> down_convs_;
};
TORCH_MODULE(NafNet);

// Official state-dict names and shapes of a network with these options, in registration order.
std::vector<std::pair<std::string, std::vector<int64_t>>> NafNetExpectedTensors(
    const NafNetOptions& options);
// The network's parameters under their official names (CPU float32 copies).
std::map<std::string, at::Tensor> NafNetStateDict(NafNetImpl& net);

// Official key names from safetensors; refuses missing keys, wrong shapes, non-finite values
// (FileError naming the file and key). Returns the WeightsRecord ({"file","sha256"}).
Json LoadNafNetWeights(NafNetImpl& net, const std::string& path);
void SaveNafNetWeights(NafNetImpl& net, const std::string& path);  // atomic, official keys
// Inference on HxWx3 sRGB float images (no grad, eval mode, whole image, padding handled):
// N0 when render is undefined, Ng([blurry, render]) otherwise. Returns HxWx3 clamped to [0,1].
at::Tensor RunNafNet(NafNetImpl& net, const at::Tensor& blurry_hwc,
                     const at::Tensor& render_hwc = at::Tensor());

}  // namespace wsnerf
