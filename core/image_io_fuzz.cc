// libFuzzer target: the image decode wrapper (ReadImage through OpenImageIO). The first byte
// picks the file extension (OpenImageIO chooses the decoder by it, then by content).
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/error.h"
#include "core/fuzz_input.h"
#include "core/image_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const char* kExtensions[] = {"png", "jpg", "bmp", "tif", "exr", "ppm"};
  if (size < 1) return 0;
  const std::string ext = kExtensions[data[0] % 6];
  const std::string path = wsnerf::fuzz::WriteScratch("input." + ext, data + 1, size - 1);
  try {
    wsnerf::ImageReadOptions options;
    options.drop_alpha = (data[0] & 0x80) == 0;
    wsnerf::Image image = wsnerf::ReadImage(path, options);
    (void)image.data.sum().item<float>();
  } catch (const wsnerf::UserError&) {
  }
  return 0;
}
