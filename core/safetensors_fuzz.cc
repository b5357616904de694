// libFuzzer target: the safetensors reader (ParseSafetensors, then Get with and without a shape).
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/error.h"
#include "core/safetensors.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    wsnerf::SafetensorsFile file = wsnerf::ParseSafetensors(bytes, "fuzz.safetensors");
    for (const auto& [name, tensor] : file.tensors) {
      (void)file.Get(name);
      if (tensor.numel() > 0 && tensor.numel() < (1 << 16)) (void)tensor.to(at::kDouble).sum();
      try {
        (void)file.Get(name, {2, 3});
      } catch (const wsnerf::UserError&) {
      }
    }
  } catch (const wsnerf::UserError&) {
  }
  return 0;
}
