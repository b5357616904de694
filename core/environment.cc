#include "core/environment.h"

#include <ATen/Parallel.h>
#include <dlfcn.h>
#include <link.h>
#include <torch/csrc/api/include/torch/version.h>

#include <cstdlib>
#include <string>
#include <thread>

#ifndef WSNERF_VERSION
#define WSNERF_VERSION "unknown"
#endif
#ifndef WSNERF_GIT_COMMIT
#define WSNERF_GIT_COMMIT "unknown"
#endif

namespace wsnerf {
namespace {

int FindBlas(struct dl_phdr_info* info, size_t, void* data) {
  std::string name = info->dlpi_name != nullptr ? info->dlpi_name : "";
  auto* out = static_cast<std::string*>(data);
  if (name.find("libblas") != std::string::npos || name.find("libopenblas") != std::string::npos ||
      name.find("libatlas") != std::string::npos || name.find("libmkl") != std::string::npos) {
    if (out->empty()) *out = name;
  }
  return 0;
}

}  // namespace

std::string ProjectVersion() { return WSNERF_VERSION; }
std::string GitCommit() { return WSNERF_GIT_COMMIT; }
std::string LibtorchVersion() { return TORCH_VERSION; }

std::string BlasLibrary() {
  std::string found;
  dl_iterate_phdr(FindBlas, &found);
  if (found.empty()) return "none loaded";
  // Debian's libblas.so.3 is an alternatives symlink: report the file it resolves to.
  char resolved[4096];
  if (realpath(found.c_str(), resolved) != nullptr) found = resolved;
  return found;
}

int NumThreads() { return at::get_num_threads(); }

void UseAllCores() {
  if (std::getenv("OMP_NUM_THREADS") != nullptr) return;
  const unsigned cores = std::thread::hardware_concurrency();
  if (cores > 0) at::set_num_threads(static_cast<int>(cores));
}

Json EnvironmentJson(const std::string& device) {
  return Json{{"wsnerf_version", ProjectVersion()},
              {"git_commit", GitCommit()},
              {"libtorch", LibtorchVersion()},
              {"blas", BlasLibrary()},
              {"threads", NumThreads()},
              {"device", device}};
}

}  // namespace wsnerf
