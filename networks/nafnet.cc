#include "networks/nafnet.h"

#include <torch/nn/modules/pixelshuffle.h>
#include <torch/nn/modules/pooling.h>

#include <cmath>
#include <set>

#include "core/error.h"
#include "core/image.h"
#include "core/safetensors.h"

namespace wsnerf {
namespace {

using torch::nn::Conv2d;
using torch::nn::Conv2dOptions;

Conv2d MakeConv(int64_t in, int64_t out, int64_t kernel, int64_t stride = 1, int64_t groups = 1,
                bool bias = true) {
  return Conv2d(Conv2dOptions(in, out, kernel)
                    .stride(stride)
                    .padding(kernel == 3 ? 1 : 0)
                    .groups(groups)
                    .bias(bias));
}

// A 1x1 convolution of one image whose result does not depend on the thread count. libtorch
// 1.13 picks the backend by thread count for exactly this case (ATen Convolution.cpp,
// ConvParams::use_mkldnn: "for 1x1 filters, MKLDNN is faster than THNN when multi-threaded"):
// an unstrided 1x1 convolution of fewer than 16 images with more than 20480 input values runs
// its native kernel (one GEMM per image) on one thread and oneDNN on more, and the two round
// differently (~1 ulp; it moved N0/Ng's estimates and so deepdeblurrf's and ws-nerf's metrics
// between --threads 1 and 2). Here one image is always that GEMM (bit-identical to libtorch's
// one-thread result; BLAS threads do not follow --threads), and was as fast as oneDNN or
// faster at 2 threads. Batches (train-deblur's training crops) keep libtorch's choice.
at::Tensor Conv1x1(torch::nn::Conv2dImpl& conv, const at::Tensor& x) {
  const auto& o = conv.options;
  const at::Tensor& w = conv.weight;
  const auto* padding = c10::get_if<torch::ExpandingArray<2>>(&o.padding());
  const bool plain_1x1 = w.dim() == 4 && w.size(2) == 1 && w.size(3) == 1 && o.groups() == 1 &&
                         (*o.stride())[0] == 1 && (*o.stride())[1] == 1 &&
                         (*o.dilation())[0] == 1 && (*o.dilation())[1] == 1 && padding != nullptr &&
                         (**padding)[0] == 0 && (**padding)[1] == 0;
  if (!plain_1x1 || x.dim() != 4 || x.size(0) != 1 || !x.is_cpu() || x.is_mkldnn() ||
      x.scalar_type() != at::kFloat || w.scalar_type() != at::kFloat) {
    return conv.forward(x);
  }
  const int64_t co = w.size(0), ci = w.size(1);
  const at::Tensor xm = x.contiguous().view({ci, x.size(2) * x.size(3)});
  const at::Tensor wm = w.reshape({co, ci});
  const at::Tensor y =
      conv.bias.defined() ? at::addmm(conv.bias.unsqueeze(1), wm, xm) : at::mm(wm, xm);
  return y.view({1, co, x.size(2), x.size(3)});
}

// Official NAFBlock(c) parameters in state-dict order (own parameters first, then children in
// construction order: conv1, conv2, conv3, sca, conv4, conv5, norm1, norm2).
void AppendBlockTensors(const std::string& prefix, int64_t c,
                        std::vector<std::pair<std::string, std::vector<int64_t>>>* out) {
  const int64_t dw = 2 * c;
  auto add = [&](const std::string& name, std::vector<int64_t> shape) {
    out->emplace_back(prefix + name, std::move(shape));
  };
  add("beta", {1, c, 1, 1});
  add("gamma", {1, c, 1, 1});
  add("conv1.weight", {dw, c, 1, 1});
  add("conv1.bias", {dw});
  add("conv2.weight", {dw, 1, 3, 3});
  add("conv2.bias", {dw});
  add("conv3.weight", {c, dw / 2, 1, 1});
  add("conv3.bias", {c});
  add("sca.1.weight", {dw / 2, dw / 2, 1, 1});
  add("sca.1.bias", {dw / 2});
  add("conv4.weight", {2 * c, c, 1, 1});
  add("conv4.bias", {2 * c});
  add("conv5.weight", {c, c, 1, 1});
  add("conv5.bias", {c});
  add("norm1.weight", {c});
  add("norm1.bias", {c});
  add("norm2.weight", {c});
  add("norm2.bias", {c});
}

// An empty Sequential refuses forward(); a level with zero blocks is the identity.
at::Tensor RunBlocks(torch::nn::SequentialImpl& blocks, const at::Tensor& x) {
  return blocks.is_empty() ? x : blocks.forward(x);
}

}  // namespace

void NafNetOptions::Check() const {
  WSNERF_USER_CHECK(in_channels >= 3 && in_channels <= 64,
                    "nafnet.in_channels must be in [3, 64] (3: N0, 6: Ng), got ", in_channels);
  WSNERF_USER_CHECK(width >= 1 && width <= 1024, "nafnet.width must be in [1, 1024], got ", width);
  WSNERF_USER_CHECK(middle_blocks >= 0 && middle_blocks <= 256,
                    "nafnet.middle_blocks must be in [0, 256], got ", middle_blocks);
  WSNERF_USER_CHECK(!encoder_blocks.empty() && encoder_blocks.size() <= 8,
                    "nafnet.encoder_blocks needs 1 to 8 levels, got ", encoder_blocks.size());
  // The decoders must climb back to `width` channels for the ending conv (the official
  // constructor would build a network whose ending conv does not fit otherwise).
  WSNERF_USER_CHECK(decoder_blocks.size() == encoder_blocks.size(),
                    "nafnet.decoder_blocks needs as many levels as encoder_blocks (",
                    encoder_blocks.size(), "), got ", decoder_blocks.size());
  for (int n : encoder_blocks) {
    WSNERF_USER_CHECK(n >= 0 && n <= 256, "nafnet.encoder_blocks entries must be in [0, 256]");
  }
  for (int n : decoder_blocks) {
    WSNERF_USER_CHECK(n >= 0 && n <= 256, "nafnet.decoder_blocks entries must be in [0, 256]");
  }
  WSNERF_USER_CHECK(tlc_train_size == 0 || (tlc_train_size >= 16 && tlc_train_size <= 4096),
                    "nafnet.tlc_train_size must be 0 (off) or in [16, 4096], got ", tlc_train_size);
}

int64_t NafNetOptions::TlcKernel(int level) const {
  if (tlc_train_size == 0) return 0;
  const int64_t train = tlc_train_size;
  const int64_t base = static_cast<int64_t>(train * 1.5);
  return std::max<int64_t>(1, ((train >> level) * base) / train);
}

Json NafNetOptionsToJson(const NafNetOptions& o) {
  return Json{{"in_channels", o.in_channels},       {"width", o.width},
              {"middle_blocks", o.middle_blocks},   {"encoder_blocks", o.encoder_blocks},
              {"decoder_blocks", o.decoder_blocks}, {"tlc_train_size", o.tlc_train_size}};
}

void ReadNafNetOptions(const Json& json, const std::string& context, NafNetOptions* o) {
  JsonObjectReader reader(json, context);
  reader.Read("in_channels", &o->in_channels);
  reader.Read("width", &o->width);
  reader.Read("middle_blocks", &o->middle_blocks);
  reader.Read("encoder_blocks", &o->encoder_blocks);
  reader.Read("decoder_blocks", &o->decoder_blocks);
  reader.Read("tlc_train_size", &o->tlc_train_size);
  reader.Finish();
}

LayerNorm2dImpl::LayerNorm2dImpl(int64_t channels, double eps) : eps_(eps) {
  weight = register_parameter("weight", at::ones({channels}));
  bias = register_parameter("bias", at::zeros({channels}));
}

at::Tensor LayerNorm2dImpl::forward(const at::Tensor& x) {
  WSNERF_CHECK(x.dim() == 4 && x.size(1) == weight.size(0), "LayerNorm2d: expected [N,",
               weight.size(0), ",H,W], got ", x.sizes());
  // Normalizing the last axis of the NHWC view is the official per-pixel channel statistic.
  // Measured on 2 cores (width 8 and 16, 4x64x64 crops, forward + backward): this beats the
  // plain composite of mean/var ops by ~10-20%, and returning NCHW-contiguous memory beats
  // handing channels-last strides to the convolutions.
  const at::Tensor y = at::layer_norm(x.permute({0, 2, 3, 1}), {x.size(1)}, weight, bias, eps_);
  return y.permute({0, 3, 1, 2}).contiguous();
}

at::Tensor NafNetChannelPool(const at::Tensor& x, int64_t k) {
  const int64_t h = x.size(2), w = x.size(3);
  if (k <= 0 || (k >= h && k >= w)) return x.mean({2, 3}, /*keepdim=*/true);
  // local_arch.AvgPool2d (fast_imp=False): integral image, box sums, replicate padding.
  at::Tensor s = x.cumsum(-1).cumsum(-2);
  s = at::constant_pad_nd(s, {1, 0, 1, 0}, 0.0);
  const int64_t k1 = std::min(h, k), k2 = std::min(w, k);
  using at::indexing::None;
  using at::indexing::Slice;
  const at::Tensor s1 = s.index({Slice(), Slice(), Slice(None, -k1), Slice(None, -k2)});
  const at::Tensor s2 = s.index({Slice(), Slice(), Slice(None, -k1), Slice(k2, None)});
  const at::Tensor s3 = s.index({Slice(), Slice(), Slice(k1, None), Slice(None, -k2)});
  const at::Tensor s4 = s.index({Slice(), Slice(), Slice(k1, None), Slice(k2, None)});
  at::Tensor out = (s4 + s1 - s2 - s3) / static_cast<double>(k1 * k2);
  const int64_t oh = out.size(2), ow = out.size(3);
  return at::replication_pad2d(out,
                               {(w - ow) / 2, (w - ow + 1) / 2, (h - oh) / 2, (h - oh + 1) / 2});
}

NafBlockImpl::NafBlockImpl(int64_t c, int64_t tlc_kernel) : tlc_kernel_(tlc_kernel) {
  const int64_t dw = 2 * c;
  beta_ = register_parameter("beta", at::zeros({1, c, 1, 1}));
  gamma_ = register_parameter("gamma", at::zeros({1, c, 1, 1}));
  conv1_ = register_module("conv1", MakeConv(c, dw, 1));
  conv2_ = register_module("conv2", MakeConv(dw, dw, 3, 1, /*groups=*/dw));
  conv3_ = register_module("conv3", MakeConv(dw / 2, c, 1));
  sca_conv_ = MakeConv(dw / 2, dw / 2, 1);
  sca_ = register_module("sca", torch::nn::Sequential(torch::nn::AdaptiveAvgPool2d(1), sca_conv_));
  conv4_ = register_module("conv4", MakeConv(c, 2 * c, 1));
  conv5_ = register_module("conv5", MakeConv(c, c, 1));
  norm1_ = register_module("norm1", LayerNorm2d(c));
  norm2_ = register_module("norm2", LayerNorm2d(c));
}

at::Tensor NafBlockImpl::forward(const at::Tensor& inp) {
  at::Tensor x = conv2_->forward(Conv1x1(*conv1_, norm1_->forward(inp)));
  std::vector<at::Tensor> halves = x.chunk(2, 1);  // SimpleGate
  x = halves[0] * halves[1];
  x = x * Conv1x1(*sca_conv_, NafNetChannelPool(x, tlc_kernel_));
  x = Conv1x1(*conv3_, x);
  const at::Tensor y = inp + x * beta_;
  x = Conv1x1(*conv4_, norm2_->forward(y));
  halves = x.chunk(2, 1);
  x = Conv1x1(*conv5_, halves[0] * halves[1]);
  return y + x * gamma_;
}

NafNetImpl::NafNetImpl(const NafNetOptions& options) : options_(options) {
  options_.Check();
  const int64_t width = options_.width;
  intro_ = register_module("intro", MakeConv(options_.in_channels, width, 3));
  ending_ = register_module("ending", MakeConv(width, 3, 3));
  encoders_ = register_module("encoders", torch::nn::ModuleList());
  decoders_ = register_module("decoders", torch::nn::ModuleList());
  middle_blks_ = register_module("middle_blks", torch::nn::Sequential());
  ups_ = register_module("ups", torch::nn::ModuleList());
  downs_ = register_module("downs", torch::nn::ModuleList());
  int64_t chan = width;
  const int levels = static_cast<int>(options_.encoder_blocks.size());
  for (int level = 0; level < levels; ++level) {
    torch::nn::Sequential blocks;
    for (int j = 0; j < options_.encoder_blocks[level]; ++j) {
      blocks->push_back(NafBlock(chan, options_.TlcKernel(level)));
    }
    encoders_->push_back(blocks);
    encoder_seq_.push_back(blocks);
    down_convs_.push_back(MakeConv(chan, 2 * chan, 2, 2));
    downs_->push_back(down_convs_.back());
    chan *= 2;
  }
  for (int j = 0; j < options_.middle_blocks; ++j) {
    middle_blks_->push_back(NafBlock(chan, options_.TlcKernel(levels)));
  }
  for (int i = 0; i < levels; ++i) {
    up_seq_.push_back(torch::nn::Sequential(MakeConv(chan, 2 * chan, 1, 1, 1, /*bias=*/false),
                                            torch::nn::PixelShuffle(2)));
    ups_->push_back(up_seq_.back());
    chan /= 2;
    torch::nn::Sequential blocks;
    for (int j = 0; j < options_.decoder_blocks[i]; ++j) {
      blocks->push_back(NafBlock(chan, options_.TlcKernel(levels - 1 - i)));
    }
    decoders_->push_back(blocks);
    decoder_seq_.push_back(blocks);
  }
}

at::Tensor NafNetImpl::forward(const at::Tensor& input) {
  WSNERF_USER_CHECK(input.dim() == 4 && input.size(1) == options_.in_channels,
                    "NAFNet: expected input [N,", options_.in_channels, ",H,W], got ",
                    input.sizes());
  const int64_t h = input.size(2), w = input.size(3);
  const int64_t m = options_.PadMultiple();
  const int64_t ph = (m - h % m) % m, pw = (m - w % m) % m;
  const at::Tensor inp = (ph || pw) ? at::constant_pad_nd(input, {0, pw, 0, ph}, 0.0) : input;
  at::Tensor x = intro_->forward(inp);
  std::vector<at::Tensor> skips;
  const size_t levels = encoder_seq_.size();
  for (size_t i = 0; i < levels; ++i) {
    x = RunBlocks(*encoder_seq_[i], x);
    skips.push_back(x);
    x = down_convs_[i]->forward(x);
  }
  x = RunBlocks(*middle_blks_, x);
  for (size_t i = 0; i < levels; ++i) {
    // ups.i = [1x1 conv, PixelShuffle(2)].
    x = at::pixel_shuffle(Conv1x1(*up_seq_[i]->ptr<torch::nn::Conv2dImpl>(0), x), 2) +
        skips[levels - 1 - i];
    x = RunBlocks(*decoder_seq_[i], x);
  }
  x = ending_->forward(x);
  // Residual on the blurry channels (channels 0..2) of the padded input, then crop.
  x = x + inp.slice(1, 0, 3);
  return x.slice(2, 0, h).slice(3, 0, w);
}

std::vector<std::pair<std::string, std::vector<int64_t>>> NafNetExpectedTensors(
    const NafNetOptions& options) {
  options.Check();
  std::vector<std::pair<std::string, std::vector<int64_t>>> out;
  const int64_t width = options.width;
  out.push_back({"intro.weight", {width, options.in_channels, 3, 3}});
  out.push_back({"intro.bias", {width}});
  out.push_back({"ending.weight", {3, width, 3, 3}});
  out.push_back({"ending.bias", {3}});
  const int levels = static_cast<int>(options.encoder_blocks.size());
  std::vector<int64_t> level_chan;
  int64_t chan = width;
  for (int i = 0; i < levels; ++i) {
    level_chan.push_back(chan);
    for (int j = 0; j < options.encoder_blocks[i]; ++j) {
      AppendBlockTensors("encoders." + std::to_string(i) + "." + std::to_string(j) + ".", chan,
                         &out);
    }
    chan *= 2;
  }
  const int64_t bottom = chan;
  for (int i = 0; i < levels; ++i) {
    chan /= 2;
    for (int j = 0; j < options.decoder_blocks[i]; ++j) {
      AppendBlockTensors("decoders." + std::to_string(i) + "." + std::to_string(j) + ".", chan,
                         &out);
    }
  }
  for (int j = 0; j < options.middle_blocks; ++j) {
    AppendBlockTensors("middle_blks." + std::to_string(j) + ".", bottom, &out);
  }
  chan = bottom;
  for (int i = 0; i < levels; ++i) {
    out.push_back({"ups." + std::to_string(i) + ".0.weight", {2 * chan, chan, 1, 1}});
    chan /= 2;
  }
  for (int i = 0; i < levels; ++i) {
    const int64_t c = level_chan[i];
    out.push_back({"downs." + std::to_string(i) + ".weight", {2 * c, c, 2, 2}});
    out.push_back({"downs." + std::to_string(i) + ".bias", {2 * c}});
  }
  return out;
}

std::map<std::string, at::Tensor> NafNetStateDict(NafNetImpl& net) {
  std::map<std::string, at::Tensor> out;
  for (const auto& item : net.named_parameters(/*recurse=*/true)) {
    out[item.key()] = item.value().detach().to(at::kCPU, at::kFloat).contiguous().clone();
  }
  return out;
}

Json LoadNafNetWeights(NafNetImpl& net, const std::string& path) {
  const SafetensorsFile file = ReadSafetensors(path);
  auto params = net.named_parameters(/*recurse=*/true);
  std::set<std::string> expected;
  for (const auto& item : params) expected.insert(item.key());
  std::string unexpected;
  int unexpected_count = 0;
  for (const auto& [name, tensor] : file.tensors) {
    if (expected.count(name)) continue;
    if (unexpected_count++ < 5) unexpected += (unexpected.empty() ? "'" : ", '") + name + "'";
  }
  WSNERF_FILE_CHECK(unexpected_count == 0, path, unexpected_count,
                    " tensor(s) this NAFNet configuration does not have (", unexpected,
                    unexpected_count > 5 ? ", ..." : "",
                    "): the file was made for another width, depth or input channel count");
  // Validate everything before changing any parameter: a refused file leaves the net intact.
  std::vector<std::pair<at::Tensor, at::Tensor>> copies;
  for (const auto& item : params) {
    const at::Tensor& source = file.Get(item.key(), item.value().sizes());
    WSNERF_FILE_CHECK(source.is_floating_point(), path, "tensor '", item.key(),
                      "' is not floating point");
    const at::Tensor as_float = source.to(at::kFloat);
    WSNERF_FILE_CHECK(at::isfinite(as_float).all().item<bool>(), path, "tensor '", item.key(),
                      "' holds NaN or Inf values");
    copies.emplace_back(item.value(), as_float);
  }
  at::NoGradGuard no_grad;
  for (auto& [param, value] : copies) param.copy_(value.to(param.device(), param.scalar_type()));
  return Json{{"file", path}, {"sha256", file.sha256}};
}

void SaveNafNetWeights(NafNetImpl& net, const std::string& path) {
  WriteSafetensors(
      path, NafNetStateDict(net),
      {{"format", "nafnet"}, {"wsnerf_nafnet_options", NafNetOptionsToJson(net.options()).dump()}});
}

at::Tensor RunNafNet(NafNetImpl& net, const at::Tensor& blurry_hwc, const at::Tensor& render_hwc) {
  WSNERF_USER_CHECK(blurry_hwc.defined() && blurry_hwc.dim() == 3 && blurry_hwc.size(2) == 3,
                    "RunNafNet: blurry image must be HxWx3, got ",
                    blurry_hwc.defined() ? blurry_hwc.sizes() : at::IntArrayRef{});
  const int expected = render_hwc.defined() ? 6 : 3;
  WSNERF_USER_CHECK(net.options().in_channels == expected, "RunNafNet: the network takes ",
                    net.options().in_channels, " channels but ", expected, " were given (",
                    render_hwc.defined() ? "blurry + render" : "blurry only", ")");
  at::NoGradGuard no_grad;
  const bool was_training = net.is_training();
  net.eval();
  const at::Device device = net.parameters().front().device();
  at::Tensor x = ToNchw(blurry_hwc.to(at::kFloat));
  if (render_hwc.defined()) {
    WSNERF_USER_CHECK(render_hwc.sizes() == blurry_hwc.sizes(),
                      "RunNafNet: render must have the blurry image's shape ", blurry_hwc.sizes(),
                      ", got ", render_hwc.sizes());
    x = at::cat({x, ToNchw(render_hwc.to(at::kFloat))}, 1);
  }
  at::Tensor y = net.forward(x.to(device)).clamp(0.0, 1.0).to(at::kCPU);
  net.train(was_training);
  return FromNchw(y).contiguous();
}

}  // namespace wsnerf
