#pragma once
// libtorch's CPU tensors, large ones from a cache of size-classed blocks (issue 27, memory flat
// over steps). glibc's heap with mmap and trimming off (KeepFreedMemoryInHeap, which stopped the
// page-fault churn of large activations) fragments over long runs whose tensor sizes vary from
// step to step (bad-nerf's samples per step follow occupancy): measured, bad-nerf tiny on one
// thread held 187 -> 589 MB of free heap from 300 to 1200 steps while its live tensors grew only
// 80 -> 103 MB. Here a large request is rounded up to one of four size classes per octave (at
// most 25% more), served from a freed block of that class or of one up to twice its size when
// there is one (a step's sizes vary: mapping while a bigger block idles only adds memory), else
// mapped fresh; a freed block is kept for reuse, and the blocks freed longest ago are unmapped
// while the cache is over its cap. Blocks never touch glibc's heap, so nothing fragments; small requests go to
// libtorch's own allocator as before.

#include <cstddef>
#include <cstdint>

namespace wsnerf {

// The defaults change memory and speed, never results (test PSNRs bit-identical with and without
// the cache), so they were set from measurements of the tiny motion scene (generator seed 0) and
// the main job, not tuned on quality.
struct CachingCpuAllocatorOptions {
  // Requests below this go to libtorch's default allocator (glibc: its bins handle them).
  size_t min_bytes = size_t{1} << 20;
  // Freed blocks kept for reuse, in bytes; above it the blocks freed longest ago are unmapped.
  size_t max_cached_bytes = size_t{1} << 30;
  void Check() const;
};

struct CachingCpuAllocatorStats {
  uint64_t mapped_blocks = 0;    // blocks mapped so far
  uint64_t reused_blocks = 0;    // requests served from the cache
  uint64_t unmapped_blocks = 0;  // freed blocks given back (over the cap, or released)
  size_t live_bytes = 0;         // in blocks held by tensors now (class sizes)
  size_t cached_bytes = 0;       // in freed blocks kept for reuse
  size_t peak_bytes = 0;         // max of live + cached
};

// The size class of a request of n bytes: n rounded up to 2^k * {1, 1.25, 1.5, 1.75}, then to a
// whole page.
size_t CachingCpuAllocatorClassBytes(size_t n);

// Makes libtorch's CPU tensors come from the cache (once per process; later calls change
// nothing). Returns false when it was installed already.
bool InstallCachingCpuAllocator(const CachingCpuAllocatorOptions& options = {});
bool CachingCpuAllocatorInstalled();
CachingCpuAllocatorStats GetCachingCpuAllocatorStats();
// Unmaps every cached block (live ones stay); e.g. before a process forks long-lived children.
void ReleaseCachedCpuBlocks();

}  // namespace wsnerf
