#include "core/sha256.h"

#include <openssl/evp.h>

#include <fstream>
#include <memory>
#include <vector>

#include "core/error.h"

namespace wsnerf {
namespace {

class Sha256 {
 public:
  Sha256() : ctx_(EVP_MD_CTX_new(), EVP_MD_CTX_free) {
    WSNERF_CHECK(ctx_ && EVP_DigestInit_ex(ctx_.get(), EVP_sha256(), nullptr) == 1,
                 "EVP sha256 init failed");
  }
  void Update(const void* data, size_t size) {
    WSNERF_CHECK(EVP_DigestUpdate(ctx_.get(), data, size) == 1, "EVP sha256 update failed");
  }
  std::string HexDigest() {
    unsigned char digest[EVP_MAX_MD_SIZE];
    unsigned int length = 0;
    WSNERF_CHECK(EVP_DigestFinal_ex(ctx_.get(), digest, &length) == 1, "EVP sha256 final failed");
    static const char* kHex = "0123456789abcdef";
    std::string hex;
    for (unsigned int i = 0; i < length; ++i) {
      hex.push_back(kHex[digest[i] >> 4]);
      hex.push_back(kHex[digest[i] & 15]);
    }
    return hex;
  }

 private:
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx_;
};

}  // namespace

std::string Sha256Hex(const std::string& bytes) {
  Sha256 sha;
  sha.Update(bytes.data(), bytes.size());
  return sha.HexDigest();
}

std::string Sha256File(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  WSNERF_FILE_CHECK(in.good(), path, "cannot open for hashing");
  Sha256 sha;
  std::vector<char> buffer(1 << 16);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    if (in.gcount() > 0) sha.Update(buffer.data(), static_cast<size_t>(in.gcount()));
  }
  WSNERF_FILE_CHECK(!in.bad(), path, "read error while hashing");
  return sha.HexDigest();
}

std::string Sha256Tensor(const at::Tensor& tensor) {
  at::Tensor t = tensor.detach().to(at::kCPU).contiguous();
  Sha256 sha;
  const std::string header = std::string(c10::toString(t.scalar_type())) + ":" +
                             c10::str(t.sizes());
  sha.Update(header.data(), header.size());
  sha.Update(t.data_ptr(), t.numel() * t.element_size());
  return sha.HexDigest();
}

}  // namespace wsnerf
