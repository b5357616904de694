#include "core/environment.h"

#include <ATen/Parallel.h>
#include <dlfcn.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif
#include <torch/csrc/api/include/torch/version.h>

#include <cstdlib>
#include <limits>
#include <string>
#include <thread>
#include <utility>
#ifdef __linux__
#include <unistd.h>
#endif

#include "core/caching_cpu_allocator.h"
#include "core/error.h"

#ifndef WSNERF_VERSION
#define WSNERF_VERSION "unknown"
#endif

namespace wsnerf {

const char* BuildGitCommit();  // generated at build time (cmake/WsnerfGitCommit.cmake)

std::string ProjectVersion() { return WSNERF_VERSION; }
std::string GitCommit() { return BuildGitCommit(); }
std::string LibtorchVersion() { return TORCH_VERSION; }

std::string BlasLibrary() {
  // The library that the dynamic linker binds sgemm_ to, as libtorch's matrix products do. With
  // several BLAS loaded (e.g. ATLAS pulled in by a dependency) the first in load order wins.
  void* symbol = dlsym(RTLD_DEFAULT, "sgemm_");
  Dl_info info;
  if (symbol == nullptr || dladdr(symbol, &info) == 0 || info.dli_fname == nullptr) {
    return "none loaded";
  }
  // Debian's libblas.so.3 is an alternatives symlink: report the file it resolves to.
  std::string found = info.dli_fname;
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

std::string ThreadPoolSettings() {
  auto get = [](const char* name) {
    const char* v = std::getenv(name);
    return std::string(name) + "=" + (v != nullptr ? v : "unset");
  };
  return get("OMP_WAIT_POLICY") + " " + get("OPENBLAS_THREAD_TIMEOUT") + " " +
         get("ONEDNN_PRIMITIVE_CACHE_CAPACITY");
}

void KeepFreedMemoryInHeap() {
#ifdef __GLIBC__
  // M_MMAP_THRESHOLD cannot exceed 32 MB, smaller than a step's activations: turn mmap off.
  mallopt(M_MMAP_MAX, 0);
  // -1 disables trimming completely (mallopt(3)); INT_MAX still gave back a top chunk above
  // 2 GB, so a 7-camera x 4096-pixel float32 step (~5 GB peak) re-faulted gigabytes per step
  // (34% kernel time, 781k minor faults per step, measured with wsnerf_trainer_bench).
  mallopt(M_TRIM_THRESHOLD, -1);
#endif
}

void ReexecWithQuietThreadPools(char** argv) {
#ifdef __linux__
  if (std::getenv("WSNERF_KEEP_ENV") != nullptr) return;
  bool changed = false;
  for (const auto& [name, value] : {std::pair<const char*, const char*>{"OMP_WAIT_POLICY", "PASSIVE"},
                                    {"OPENBLAS_THREAD_TIMEOUT", "4"}}) {
    if (std::getenv(name) == nullptr) {
      setenv(name, value, 0);
      changed = true;
    }
  }
  // WSNERF_KEEP_ENV also guards against a loop should the variables not survive exec.
  if (!changed) return;
  setenv("WSNERF_KEEP_ENV", "1", 1);
  execv("/proc/self/exe", argv);
  unsetenv("WSNERF_KEEP_ENV");  // exec failed: go on with the spinning pools
#else
  (void)argv;
#endif
}

void UseCachingCpuAllocator() {
  const char* choice = std::getenv("WSNERF_CPU_ALLOCATOR");
  const std::string name = choice != nullptr ? choice : "cache";
  WSNERF_USER_CHECK(name == "cache" || name == "default", "WSNERF_CPU_ALLOCATOR=", name,
                    ": expected 'cache' (the default) or 'default' (libtorch's, glibc's heap)");
  if (name == "cache") InstallCachingCpuAllocator();
}

Json CpuAllocatorJson() {
  if (!CachingCpuAllocatorInstalled()) return {{"name", "default"}};
  const CachingCpuAllocatorStats s = GetCachingCpuAllocatorStats();
  return {{"name", "cache"},
          {"peak_bytes", s.peak_bytes},
          {"live_bytes", s.live_bytes},
          {"cached_bytes", s.cached_bytes},
          {"mapped_blocks", s.mapped_blocks},
          {"reused_blocks", s.reused_blocks},
          {"unmapped_blocks", s.unmapped_blocks}};
}

void CapOneDnnPrimitiveCache() {
  // oneDNN reads it when it creates its first primitive, so setting it here is early enough.
  setenv("ONEDNN_PRIMITIVE_CACHE_CAPACITY", "128", /*overwrite=*/0);
}

void ConfigureProcess() {
  UseAllCores();
  KeepFreedMemoryInHeap();
  UseCachingCpuAllocator();
  CapOneDnnPrimitiveCache();
}

Json EnvironmentJson(const std::string& device) {
  return Json{{"wsnerf_version", ProjectVersion()},
              {"git_commit", GitCommit()},
              {"libtorch", LibtorchVersion()},
              {"blas", BlasLibrary()},
              {"threads", NumThreads()},
              {"thread_pools", ThreadPoolSettings()},
              {"cpu_allocator", CpuAllocatorJson()},
              {"device", device}};
}

}  // namespace wsnerf
