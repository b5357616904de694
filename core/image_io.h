#pragma once
// Image files through OpenImageIO: PNG (8/16-bit), JPEG, BMP, TIFF, EXR.

#include <string>

#include "core/image.h"

namespace wsnerf {

struct ImageReadOptions {
  // Drop an alpha channel (default) or composite over black ("premultiply") when false.
  bool drop_alpha = true;
  // Gray files are expanded to three equal channels.
  bool expand_gray = true;
  // Color space assumed for integer files; float files (EXR, float TIFF) are read as linear.
  ColorSpace integer_color_space = ColorSpace::kSrgb;
  void Check() const {}
};

struct ImageWriteOptions {
  int bits = 8;  // 8 or 16 for PNG/TIFF; EXR is always float (half for .exr unless float_exr)
  bool float_exr = true;
  void Check() const;
};

// Reads an image file; a missing, corrupt, truncated or unsupported file throws FileError.
Image ReadImage(const std::string& path, const ImageReadOptions& options = {});

// Writes atomically (temp file + rename). Integer formats get sRGB data (a linear image is
// encoded first); EXR gets linear data (an sRGB image is decoded first).
void WriteImage(const std::string& path, const Image& image, const ImageWriteOptions& options = {});

// Lower-case extension without the dot.
std::string FileExtension(const std::string& path);

}  // namespace wsnerf
