#pragma once
// Helpers for the libFuzzer targets (*_fuzz.cc) only: readers that take a path get the fuzzer's
// bytes through a scratch file in a per-process folder (tmpfs when /dev/shm exists).

#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace wsnerf::fuzz {

inline const std::string& ScratchDir() {
  static const std::string dir = [] {
    namespace fs = std::filesystem;
    const fs::path base = fs::is_directory("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
    fs::path d = base / ("wsnerf_fuzz_" + std::to_string(::getpid()));
    fs::create_directories(d);
    return d.string();
  }();
  return dir;
}

// Writes `bytes` to ScratchDir()/name and returns the path.
inline std::string WriteScratch(const std::string& name, const uint8_t* data, size_t size) {
  const std::string path = ScratchDir() + "/" + name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}
inline std::string WriteScratch(const std::string& name, const std::string& bytes) {
  return WriteScratch(name, reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
}

// Splits an input into `n` parts: a header of n-1 little-endian uint16 lengths, then the parts
// (the last takes the rest). Lengths beyond the input are clamped. Used by multi-file readers.
inline std::vector<std::string> SplitParts(const uint8_t* data, size_t size, int n) {
  std::vector<std::string> parts;
  const size_t header = 2 * static_cast<size_t>(n - 1);
  if (size < header) {
    parts.assign(n, "");
    return parts;
  }
  size_t pos = header;
  for (int i = 0; i < n - 1; ++i) {
    size_t len = data[2 * i] | (static_cast<size_t>(data[2 * i + 1]) << 8);
    len = std::min(len, size - pos);
    parts.emplace_back(reinterpret_cast<const char*>(data + pos), len);
    pos += len;
  }
  parts.emplace_back(reinterpret_cast<const char*>(data + pos), size - pos);
  return parts;
}

}  // namespace wsnerf::fuzz
