#pragma once
// SHA-256 (OpenSSL libcrypto) of bytes, files and tensors, as lower-case hex.

#include <ATen/ATen.h>

#include <string>

namespace wsnerf {

std::string Sha256Hex(const std::string& bytes);
std::string Sha256File(const std::string& path);  // streams; FileError when unreadable
// Hash of dtype, shape and the contiguous data bytes: equal tensors give equal hashes.
std::string Sha256Tensor(const at::Tensor& tensor);

}  // namespace wsnerf
