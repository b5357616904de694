#pragma once
// Image: float32 HxWx3 tensor (CPU) with an explicit color space. The sRGB transfer curve lives
// in this file's functions and nowhere else.

#include <ATen/ATen.h>

#include <string>
#include "core/enum_names.h"

namespace wsnerf {

enum class ColorSpace { kSrgb, kLinear };
WSNERF_ENUM_NAMES(ColorSpace, {{ColorSpace::kSrgb, "srgb"}, {ColorSpace::kLinear, "linear"}})

std::string ColorSpaceName(ColorSpace space);        // "srgb" | "linear"
ColorSpace ParseColorSpace(const std::string& name);  // throws UserError on anything else

struct Image {
  at::Tensor data;  // float32, HxWxC (C = 3 unless stated), contiguous, values in [0,1] for sRGB
  ColorSpace color_space = ColorSpace::kSrgb;

  int64_t Height() const { return data.size(0); }
  int64_t Width() const { return data.size(1); }
  int64_t Channels() const { return data.size(2); }
  bool Empty() const { return !data.defined() || data.numel() == 0; }
  // Throws std::logic_error unless data is a defined float32 HxWxC CPU tensor.
  void CheckValid() const;
};

// Exact IEC 61966-2-1 curves, elementwise, any shape, float32 or float64.
at::Tensor SrgbToLinear(const at::Tensor& srgb);
at::Tensor LinearToSrgb(const at::Tensor& linear);
float SrgbToLinear(float v);
float LinearToSrgb(float v);

Image ToLinear(const Image& image);  // no-op copy when already linear
Image ToSrgb(const Image& image);    // no-op copy when already sRGB

// HxWxC <-> 1xCxHxW for networks.
at::Tensor ToNchw(const at::Tensor& hwc);
at::Tensor FromNchw(const at::Tensor& nchw);

// Rounds to the 8-bit grid a PNG would store: round(clamp(x,0,1)*255)/255.
at::Tensor QuantizeTo8Bit(const at::Tensor& x);

}  // namespace wsnerf
