#include "metrics/niqe_bundled_model.h"

#include <cstdlib>
#include <filesystem>

#include "core/error.h"
#include "core/sha256.h"

namespace wsnerf {

std::optional<std::string> BundledNiqeModelPath() {
  std::string path;
  if (const char* env = std::getenv("WSNERF_NIQE_MODEL"); env != nullptr && *env != '\0') {
    path = env;
  } else {
#ifdef WSNERF_BUNDLED_NIQE_MODEL
    path = WSNERF_BUNDLED_NIQE_MODEL;
#endif
  }
  std::error_code ec;
  if (path.empty() || !std::filesystem::is_regular_file(path, ec)) return std::nullopt;
  // 8 KB: hashing it at every evaluator construction costs nothing measurable.
  const std::string sha = Sha256File(path);
  WSNERF_FILE_CHECK(sha == kBundledNiqeModelSha256, path,
                    "is not the official NIQE pristine model (sha256 ", sha, ", expected ",
                    kBundledNiqeModelSha256, "); name other models with --niqe-model");
  return path;
}

}  // namespace wsnerf
