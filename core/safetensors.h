#pragma once
// safetensors reader and writer (our own code: no Debian library exists). Validates the header
// length, JSON header, dtype sizes and that offsets are contiguous, ordered and in bounds.

#include <ATen/ATen.h>

#include <map>
#include <string>

namespace wsnerf {

struct SafetensorsFile {
  std::map<std::string, at::Tensor> tensors;        // CPU tensors owning their data
  std::map<std::string, std::string> metadata;      // the optional "__metadata__" entries
  std::string sha256;                               // of the whole file
  bool Has(const std::string& name) const { return tensors.count(name) > 0; }
  // Throws UserError naming the file and the key when missing or of the wrong shape.
  const at::Tensor& Get(const std::string& name, at::IntArrayRef expected_shape = {}) const;
  std::string path;
};

SafetensorsFile ReadSafetensors(const std::string& path);
SafetensorsFile ParseSafetensors(const std::string& bytes, const std::string& name);
void WriteSafetensors(const std::string& path, const std::map<std::string, at::Tensor>& tensors,
                      const std::map<std::string, std::string>& metadata = {});
std::string SerializeSafetensors(const std::map<std::string, at::Tensor>& tensors,
                                 const std::map<std::string, std::string>& metadata = {});

}  // namespace wsnerf
