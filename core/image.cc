#include "core/image.h"

#include <cmath>

#include "core/error.h"

namespace wsnerf {

std::string ColorSpaceName(ColorSpace space) {
  return space == ColorSpace::kSrgb ? "srgb" : "linear";
}

ColorSpace ParseColorSpace(const std::string& name) {
  return ParseEnum<ColorSpace>(name, "color space");
}

void Image::CheckValid() const {
  WSNERF_CHECK(data.defined(), "image tensor is undefined");
  WSNERF_CHECK(data.dim() == 3, "image tensor must be HxWxC, got ", data.dim(), " dims");
  WSNERF_CHECK(data.scalar_type() == at::kFloat, "image tensor must be float32");
  WSNERF_CHECK(data.device().is_cpu(), "image tensor must be on the CPU");
}

// IEC 61966-2-1: linear = srgb/12.92 below 0.04045, ((srgb+0.055)/1.055)^2.4 above.
at::Tensor SrgbToLinear(const at::Tensor& srgb) {
  return at::where(srgb <= 0.04045, srgb / 12.92, at::pow((srgb + 0.055) / 1.055, 2.4));
}

at::Tensor LinearToSrgb(const at::Tensor& linear) {
  // clamp_min keeps pow away from negative bases (NaN) for the branch that where() discards.
  return at::where(linear <= 0.0031308, linear * 12.92,
                   1.055 * at::pow(linear.clamp_min(0.0031308), 1.0 / 2.4) - 0.055);
}

float SrgbToLinear(float v) {
  return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
}

float LinearToSrgb(float v) {
  return v <= 0.0031308f ? v * 12.92f : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

Image ToLinear(const Image& image) {
  if (image.color_space == ColorSpace::kLinear) return {image.data.clone(), ColorSpace::kLinear};
  return {SrgbToLinear(image.data).contiguous(), ColorSpace::kLinear};
}

Image ToSrgb(const Image& image) {
  if (image.color_space == ColorSpace::kSrgb) return {image.data.clone(), ColorSpace::kSrgb};
  return {LinearToSrgb(image.data).contiguous(), ColorSpace::kSrgb};
}

at::Tensor ToNchw(const at::Tensor& hwc) { return hwc.permute({2, 0, 1}).unsqueeze(0).contiguous(); }

at::Tensor FromNchw(const at::Tensor& nchw) {
  WSNERF_CHECK(nchw.dim() == 4 && nchw.size(0) == 1, "FromNchw expects 1xCxHxW");
  return nchw.squeeze(0).permute({1, 2, 0}).contiguous();
}

at::Tensor QuantizeTo8Bit(const at::Tensor& x) {
  return at::round(x.clamp(0.0, 1.0) * 255.0) / 255.0;
}

}  // namespace wsnerf
