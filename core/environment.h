#pragma once
// What the program runs on: versions of the libraries, BLAS in use, threads, device, git commit.

#include <string>

#include "core/json_config.h"

namespace wsnerf {

std::string ProjectVersion();
std::string GitCommit();  // at build time; "-dirty" when tracked files differ, "unknown" outside git
std::string LibtorchVersion();
std::string BlasLibrary();         // resolved libblas.so.3 path, e.g. ".../openblas-pthread/..."
int NumThreads();
// libtorch defaults to the number of *physical* cores it detects, which is 1 on some 2-vCPU
// machines; use every core the process may run on unless OMP_NUM_THREADS says otherwise.
void UseAllCores();
// glibc returns every freed block above 32 MB to the kernel (mmap/munmap), so each training step
// page-faults its large activations in again (measured: ~40 s of kernel time per 45 steps).
// Keep freed memory in the heap instead; a no-op outside glibc.
void KeepFreedMemoryInHeap();
// OpenBLAS worker threads spin in sched_yield for ~0.1 s after each GEMM and libgomp's workers
// spin as well, so on 2 cores the two pools steal time from each other (measured: a training
// process spent 11 s of 31 s in the kernel; 2 s with these settings, ~20% faster). Both pools read
// their settings only when the libraries load, so when OMP_WAIT_POLICY or
// OPENBLAS_THREAD_TIMEOUT is unset this sets them (PASSIVE, 4) and re-executes the program once
// (Linux; a no-op elsewhere, when WSNERF_KEEP_ENV is set, or if exec fails).
void ReexecWithQuietThreadPools(char** argv);
// "OMP_WAIT_POLICY=... OPENBLAS_THREAD_TIMEOUT=... ONEDNN_PRIMITIVE_CACHE_CAPACITY=..." as this
// process runs with.
std::string ThreadPoolSettings();
// libtorch's large CPU tensors from core/caching_cpu_allocator.h (size-classed, reused blocks:
// glibc's heap fragmented over long runs), unless WSNERF_CPU_ALLOCATOR=default; any other value
// than cache or default is a user error.
void UseCachingCpuAllocator();
// {"name": "cache" | "default"} and, for the cache, its counters so far (peak, blocks mapped and
// reused): results.json records them beside the process's peak.
Json CpuAllocatorJson();
// oneDNN keeps up to 1024 primitives by default, one per bf16 layer shape, and a run's shapes vary
// with occupancy: its cache grew 84 -> 152 MB over sharp-oracle's 1200 tiny steps (peak 0.52 ->
// 0.45 GB at 128, same speed, same results). Sets ONEDNN_PRIMITIVE_CACHE_CAPACITY=128 unless set.
void CapOneDnnPrimitiveCache();
// What main() and every benchmark call first: UseAllCores(), KeepFreedMemoryInHeap(),
// UseCachingCpuAllocator() and CapOneDnnPrimitiveCache().
void ConfigureProcess();
// Environment block of results.json.
Json EnvironmentJson(const std::string& device);

}  // namespace wsnerf
