// libFuzzer target: the .npy reader (ParseNpy). A malformed file must be a FileError, nothing else.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/error.h"
#include "core/npy.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    at::Tensor t = wsnerf::ParseNpy(bytes, "fuzz.npy");
    // What callers do next: convert and read every value.
    if (t.numel() > 0 && t.numel() < (1 << 16)) (void)t.to(at::kDouble).sum().item<double>();
  } catch (const wsnerf::UserError&) {
  }
  return 0;
}
