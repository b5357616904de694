#include "core/caching_cpu_allocator.h"

#include <c10/core/Allocator.h>
#include <c10/core/CPUAllocator.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <list>
#include <map>
#include <mutex>
#include <new>
#include <unordered_map>
#include <utility>
#include <vector>

#include "core/error.h"

namespace wsnerf {
namespace {

size_t PageBytes() {
  static const size_t page = static_cast<size_t>(sysconf(_SC_PAGESIZE));
  return page;
}

class CachingCpuAllocator final : public c10::Allocator {
 public:
  CachingCpuAllocator(const CachingCpuAllocatorOptions& options, c10::Allocator* fallback)
      : options_(options), fallback_(fallback) {}

  // The DataPtr's context is its data pointer, as libtorch's raw_allocate (oneDNN's scratch
  // buffers) requires; the block's size is found in live_.
  c10::DataPtr allocate(size_t n) const override {
    if (n < options_.min_bytes) return fallback_->allocate(n);
    size_t bytes = CachingCpuAllocatorClassBytes(n);
    void* base = nullptr;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      // The smallest cached block of this class or a larger one up to twice its size: a step's
      // sizes vary, and mapping a new block while a bigger one sits idle only adds memory.
      for (auto it = free_.lower_bound(bytes); it != free_.end() && it->first <= 2 * bytes; ++it) {
        if (it->second.empty()) continue;
        base = it->second.back()->base;
        lru_.erase(it->second.back());
        it->second.pop_back();
        bytes = it->first;
        stats_.cached_bytes -= bytes;
        ++stats_.reused_blocks;
        break;
      }
    }
    const bool mapped = base == nullptr;
    if (mapped) {
      base = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
      if (base == MAP_FAILED) {
        ReleaseCached();  // the cache may hold what the kernel will not give
        base = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
      }
      if (base == MAP_FAILED) throw std::bad_alloc();
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (mapped) ++stats_.mapped_blocks;
      live_.emplace(base, bytes);
      stats_.live_bytes += bytes;
      stats_.peak_bytes = std::max(stats_.peak_bytes, stats_.live_bytes + stats_.cached_bytes);
    }
    return {base, base, &CachingCpuAllocator::Free, c10::Device(c10::DeviceType::CPU)};
  }

  c10::DeleterFnPtr raw_deleter() const override { return &CachingCpuAllocator::Free; }

  CachingCpuAllocatorStats Stats() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return stats_;
  }

  void ReleaseCached() const {
    std::vector<std::pair<void*, size_t>> release;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const Cached& c : lru_) release.emplace_back(c.base, c.bytes);
      stats_.cached_bytes = 0;
      stats_.unmapped_blocks += lru_.size();
      lru_.clear();
      free_.clear();
    }
    for (const auto& [base, bytes] : release) munmap(base, bytes);
  }

 private:
  static void Free(void* ptr);

  // A raw pointer that is not one of ours came from the fallback (a small raw_allocate).
  // A freed block always joins the cache (unless it alone exceeds the cap); the blocks freed
  // longest ago are unmapped while the cache is over its cap. Unmapping the new block instead
  // let blocks of sizes no longer in use hold the cache for good: after a phase of other sizes
  // (measured: the field bench's plain-libtorch hash encoding) every later large request was
  // mapped and unmapped again, and the float32 MLP ran 3.7x slower.
  void Give(void* base) const {
    std::vector<std::pair<void*, size_t>> release;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = live_.find(base);
      if (it != live_.end()) {
        Recycle(it, &release);
      } else {
        release.emplace_back(base, 0);  // the fallback's (size 0: given back to it below)
      }
    }
    for (const auto& [b, n] : release) {
      if (n == 0) {
        fallback_->raw_deallocate(b);
      } else {
        munmap(b, n);
      }
    }
  }

  // Under mutex_: the live block `it` joins the cache; what has to be unmapped goes to release.
  void Recycle(std::unordered_map<void*, size_t>::iterator it,
               std::vector<std::pair<void*, size_t>>* release) const {
    void* const base = it->first;
    const size_t bytes = it->second;
    live_.erase(it);
    stats_.live_bytes -= bytes;
    const size_t before = release->size();
    if (bytes > options_.max_cached_bytes) {
      release->emplace_back(base, bytes);
    } else {
      free_[bytes].push_back(lru_.insert(lru_.end(), Cached{base, bytes}));
      stats_.cached_bytes += bytes;
    }
    while (stats_.cached_bytes > options_.max_cached_bytes) {
      const Cached oldest = lru_.front();
      std::vector<std::list<Cached>::iterator>& same = free_[oldest.bytes];
      same.erase(std::find(same.begin(), same.end(), lru_.begin()));
      lru_.pop_front();
      stats_.cached_bytes -= oldest.bytes;
      release->emplace_back(oldest.base, oldest.bytes);
    }
    stats_.unmapped_blocks += release->size() - before;
  }

  const CachingCpuAllocatorOptions options_;
  c10::Allocator* const fallback_;
  mutable std::mutex mutex_;
  struct Cached {
    void* base;
    size_t bytes;
  };
  mutable std::unordered_map<void*, size_t> live_;
  mutable std::list<Cached> lru_;  // cached blocks, freed longest ago first
  mutable std::map<size_t, std::vector<std::list<Cached>::iterator>> free_;  // by class
  mutable CachingCpuAllocatorStats stats_;
};

// Never destroyed: tensors may be freed during static destruction.
CachingCpuAllocator* g_allocator = nullptr;
std::mutex g_install_mutex;

void CachingCpuAllocator::Free(void* ptr) { g_allocator->Give(ptr); }

}  // namespace

void CachingCpuAllocatorOptions::Check() const {
  WSNERF_USER_CHECK(min_bytes >= PageBytes(), "caching CPU allocator: min_bytes ", min_bytes,
                    " must be at least a page (", PageBytes(), ")");
}

size_t CachingCpuAllocatorClassBytes(size_t n) {
  size_t octave = 1;
  while (octave * 2 <= n) octave *= 2;  // the largest power of two <= n
  const size_t quarter = std::max<size_t>(octave / 4, 1);
  size_t bytes = octave;
  while (bytes < n) bytes += quarter;
  const size_t page = PageBytes();
  return (bytes + page - 1) / page * page;
}

bool InstallCachingCpuAllocator(const CachingCpuAllocatorOptions& options) {
  options.Check();
  std::lock_guard<std::mutex> lock(g_install_mutex);
  if (g_allocator != nullptr) return false;
  g_allocator = new CachingCpuAllocator(options, c10::GetCPUAllocator());
  // Priority 1 wins over libtorch's default CPU allocator (registered at 0).
  c10::SetCPUAllocator(g_allocator, /*priority=*/1);
  return true;
}

bool CachingCpuAllocatorInstalled() { return g_allocator != nullptr; }

CachingCpuAllocatorStats GetCachingCpuAllocatorStats() {
  return g_allocator != nullptr ? g_allocator->Stats() : CachingCpuAllocatorStats{};
}

void ReleaseCachedCpuBlocks() {
  if (g_allocator != nullptr) g_allocator->ReleaseCached();
}

}  // namespace wsnerf
