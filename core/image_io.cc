#include "core/image_io.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"

namespace wsnerf {
namespace {

std::string OiioError(const OIIO::ImageInput* in) {
  std::string message = in != nullptr ? in->geterror() : OIIO::geterror();
  if (message.empty()) message = OIIO::geterror();
  if (message.empty()) message = "unknown OpenImageIO error";
  return message;
}

// 8192 x 8192: far above any benchmark image (BlurRF: 600x400), far below a memory exhaustion.
constexpr int64_t kMaxImagePixels = int64_t{1} << 26;

bool IsFloatFormat(const OIIO::TypeDesc& type) {
  return type.basetype == OIIO::TypeDesc::FLOAT || type.basetype == OIIO::TypeDesc::HALF ||
         type.basetype == OIIO::TypeDesc::DOUBLE;
}

}  // namespace

std::string FileExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

void ImageWriteOptions::Check() const {
  WSNERF_USER_CHECK(bits == 8 || bits == 16, "ImageWriteOptions.bits must be 8 or 16, got ", bits);
}

Image ReadImage(const std::string& path, const ImageReadOptions& options) {
  std::error_code ec;
  WSNERF_FILE_CHECK(std::filesystem::is_regular_file(path, ec), path, "image file does not exist");
  WSNERF_FILE_CHECK(std::filesystem::file_size(path, ec) > 0, path, "image file is empty");
  auto in = OIIO::ImageInput::open(path);
  WSNERF_FILE_CHECK(in != nullptr, path, "cannot read image: ", OiioError(nullptr));
  const OIIO::ImageSpec& spec = in->spec();
  const int width = spec.width, height = spec.height, channels = spec.nchannels;
  WSNERF_FILE_CHECK(width > 0 && height > 0 && width <= 65536 && height <= 65536, path,
                    "implausible image size ", width, "x", height);
  WSNERF_FILE_CHECK(channels >= 1 && channels <= 4, path, "unsupported channel count ", channels);
  // A header may declare any size; a few bytes of a compressed file can claim gigabytes. Decoding
  // holds two float copies, so the cap keeps a hostile file from exhausting memory.
  WSNERF_FILE_CHECK(static_cast<int64_t>(width) * height <= kMaxImagePixels, path, "image of ",
                    width, "x", height, " exceeds the limit of ", kMaxImagePixels, " pixels");
  std::vector<float> pixels(static_cast<size_t>(width) * height * channels);
  const bool ok = in->read_image(0, 0, 0, channels, OIIO::TypeDesc::FLOAT, pixels.data());
  WSNERF_FILE_CHECK(ok, path, "corrupt or truncated image: ", OiioError(in.get()));
  const bool is_float = IsFloatFormat(spec.format);
  in->close();

  const bool has_alpha = channels == 4 || channels == 2;
  const int color_channels = has_alpha ? channels - 1 : channels;
  const int out_channels = (color_channels == 1 && options.expand_gray) ? 3 : color_channels;
  at::Tensor data = at::empty({height, width, out_channels}, at::kFloat);
  float* dst = data.data_ptr<float>();
  const size_t n = static_cast<size_t>(width) * height;
  for (size_t i = 0; i < n; ++i) {
    const float* src = &pixels[i * channels];
    const float alpha = has_alpha && !options.drop_alpha ? src[channels - 1] : 1.0f;
    for (int c = 0; c < out_channels; ++c) {
      const float v = src[color_channels == 1 ? 0 : c];
      dst[i * out_channels + c] = v * alpha;
    }
  }
  if (is_float) {
    WSNERF_FILE_CHECK(at::isfinite(data).all().item<bool>(), path,
                      "image contains NaN or infinite values");
  }
  return {data, is_float ? ColorSpace::kLinear : options.integer_color_space};
}

void WriteImage(const std::string& path, const Image& image, const ImageWriteOptions& options) {
  options.Check();
  image.CheckValid();
  const std::string ext = FileExtension(path);
  const bool exr = ext == "exr";
  Image encoded = exr ? ToLinear(image) : ToSrgb(image);
  at::Tensor data = encoded.data.contiguous();
  WSNERF_USER_CHECK(at::isfinite(data).all().item<bool>(), path,
                    ": refusing to write an image with NaN or infinite values");
  const int height = static_cast<int>(data.size(0)), width = static_cast<int>(data.size(1)),
            channels = static_cast<int>(data.size(2));
  const size_t n = static_cast<size_t>(data.numel());
  const float* src = data.data_ptr<float>();

  WriteFileAtomicWith(path, [&](const std::string& temp) {
    auto out = OIIO::ImageOutput::create(temp);
    WSNERF_FILE_CHECK(out != nullptr, path, "unsupported image format '.", ext,
                      "': ", OIIO::geterror());
    bool ok = false;
    if (exr) {
      OIIO::ImageSpec spec(width, height, channels,
                           options.float_exr ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::HALF);
      ok = out->open(temp, spec) && out->write_image(OIIO::TypeDesc::FLOAT, src);
    } else if (options.bits == 16 && (ext == "png" || ext == "tif" || ext == "tiff")) {
      std::vector<uint16_t> q(n);
      for (size_t i = 0; i < n; ++i) {
        q[i] = static_cast<uint16_t>(std::lround(std::clamp(src[i], 0.0f, 1.0f) * 65535.0f));
      }
      OIIO::ImageSpec spec(width, height, channels, OIIO::TypeDesc::UINT16);
      ok = out->open(temp, spec) && out->write_image(OIIO::TypeDesc::UINT16, q.data());
    } else {
      // Explicit rounding so that the stored bytes equal QuantizeTo8Bit().
      std::vector<uint8_t> q(n);
      for (size_t i = 0; i < n; ++i) {
        q[i] = static_cast<uint8_t>(std::lround(std::clamp(src[i], 0.0f, 1.0f) * 255.0f));
      }
      OIIO::ImageSpec spec(width, height, channels, OIIO::TypeDesc::UINT8);
      if (ext == "jpg" || ext == "jpeg") spec.attribute("CompressionQuality", 95);
      ok = out->open(temp, spec) && out->write_image(OIIO::TypeDesc::UINT8, q.data());
    }
    const std::string error = ok ? "" : out->geterror();
    ok = out->close() && ok;
    WSNERF_FILE_CHECK(ok, path, "cannot write image: ", error);
    // OpenImageIO's PNG writer does not report a failed fwrite (a full disk gave a truncated
    // file and success): decode what was written before it may replace anything.
    auto check = OIIO::ImageInput::open(temp);
    std::vector<float> back(n);
    const bool readable = check != nullptr && check->spec().width == width &&
                          check->spec().height == height &&
                          check->read_image(0, 0, 0, channels, OIIO::TypeDesc::FLOAT, back.data());
    if (check) check->close();
    WSNERF_FILE_CHECK(readable, path, "the written image does not read back (disk full?): ",
                      OiioError(check.get()));
  });
}

}  // namespace wsnerf
