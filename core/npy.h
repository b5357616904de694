#pragma once
// NumPy .npy files (format v1/v2/v3): dtypes <f8, <f4, <i8, <i4, |u1; C and Fortran order.
// Reading returns a C-contiguous CPU tensor of the matching dtype.

#include <ATen/ATen.h>

#include <string>

namespace wsnerf {

at::Tensor ReadNpy(const std::string& path);
// Parses an in-memory .npy image; `name` is used in error messages.
at::Tensor ParseNpy(const std::string& bytes, const std::string& name);
// Writes a tensor (float64, float32, int64, int32, uint8) as format v1 C order, atomically.
void WriteNpy(const std::string& path, const at::Tensor& tensor);
std::string SerializeNpy(const at::Tensor& tensor);

}  // namespace wsnerf
