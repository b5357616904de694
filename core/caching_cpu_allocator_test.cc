// The caching CPU allocator (its own test program: it is installed once per process, here with
// an 8 MB cap so that the cap is reached): size classes, reuse of a freed block by a request of
// its class or up to half its size, the cap, raw allocations, tensors that work, and a step loop
// whose sizes vary that stops mapping once its classes are cached (a long run's memory flat).

#include "core/caching_cpu_allocator.h"

#include <c10/core/CPUAllocator.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <random>
#include <vector>

namespace wsnerf {
namespace {

constexpr size_t kMiB = size_t{1} << 20;

class CachingCpuAllocatorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    CachingCpuAllocatorOptions o;
    o.max_cached_bytes = 8 * kMiB;
    InstallCachingCpuAllocator(o);
  }
  // A float tensor of about `bytes`, written and read back.
  static torch::Tensor Filled(size_t bytes, float value) {
    torch::Tensor t = torch::empty({static_cast<int64_t>(bytes / sizeof(float))});
    t.fill_(value);
    return t;
  }
};

TEST_F(CachingCpuAllocatorTest, ClassesRoundUpByAtMostAQuarterToWholePages) {
  EXPECT_EQ(CachingCpuAllocatorClassBytes(kMiB), kMiB);
  EXPECT_EQ(CachingCpuAllocatorClassBytes(kMiB + 1), kMiB + kMiB / 4);
  EXPECT_EQ(CachingCpuAllocatorClassBytes(kMiB + kMiB / 3), kMiB + kMiB / 2);
  EXPECT_EQ(CachingCpuAllocatorClassBytes(2 * kMiB - 1), 2 * kMiB);
  EXPECT_EQ(CachingCpuAllocatorClassBytes(5000) % 4096, 0u);
  size_t previous = 0;
  for (size_t n = kMiB; n < 64 * kMiB; n += 77777) {
    const size_t c = CachingCpuAllocatorClassBytes(n);
    EXPECT_GE(c, n);
    EXPECT_LE(c, n + n / 4 + 4096) << n;
    EXPECT_GE(c, previous) << n;
    previous = c;
  }
}

TEST_F(CachingCpuAllocatorTest, AFreedBlockServesTheNextRequestOfItsClass) {
  ASSERT_TRUE(CachingCpuAllocatorInstalled());
  const CachingCpuAllocatorStats before = GetCachingCpuAllocatorStats();
  void* first = nullptr;
  {
    torch::Tensor t = Filled(3 * kMiB, 1.5f);
    first = t.data_ptr();
    EXPECT_EQ(GetCachingCpuAllocatorStats().live_bytes - before.live_bytes, 3 * kMiB);
  }
  torch::Tensor again = Filled(3 * kMiB - 4096, 2.5f);  // same class
  EXPECT_EQ(again.data_ptr(), first);
  EXPECT_FLOAT_EQ(again.sum().item<float>(), 2.5f * again.numel());
  const CachingCpuAllocatorStats after = GetCachingCpuAllocatorStats();
  EXPECT_EQ(after.reused_blocks - before.reused_blocks, 1u);
  EXPECT_LE(after.mapped_blocks - before.mapped_blocks, 1u);
  // Small tensors stay with libtorch's allocator.
  torch::Tensor small = torch::ones({100});
  EXPECT_EQ(GetCachingCpuAllocatorStats().live_bytes, after.live_bytes);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(again.data_ptr()) % 4096, 0u);
}

TEST_F(CachingCpuAllocatorTest, AFreedBlockUpToTwiceTheClassServesASmallerRequest) {
  ReleaseCachedCpuBlocks();
  void* three = nullptr;
  {
    torch::Tensor t = Filled(3 * kMiB, 1.0f);
    three = t.data_ptr();
  }
  const uint64_t mapped = GetCachingCpuAllocatorStats().mapped_blocks;
  {
    torch::Tensor t = Filled(2 * kMiB, 1.0f);  // class 2 MB: the 3 MB block is within 2x
    EXPECT_EQ(t.data_ptr(), three);
    EXPECT_EQ(GetCachingCpuAllocatorStats().mapped_blocks, mapped);
  }
  torch::Tensor one = Filled(kMiB, 1.0f);  // 3 MB is more than twice 1 MB: a new block
  EXPECT_NE(one.data_ptr(), three);
  EXPECT_EQ(GetCachingCpuAllocatorStats().mapped_blocks, mapped + 1);
}

// oneDNN's scratch buffers (bf16 linear layers) come through raw_allocate/raw_deallocate,
// which need the DataPtr's context to be its data and a raw deleter; small raw requests come back
// from the fallback allocator and must be freed by it.
TEST_F(CachingCpuAllocatorTest, RawAllocationsOfBothSizesRoundTrip) {
  ReleaseCachedCpuBlocks();
  c10::Allocator* allocator = c10::GetCPUAllocator();
  ASSERT_NE(allocator->raw_deleter(), nullptr);
  const CachingCpuAllocatorStats before = GetCachingCpuAllocatorStats();
  void* large = allocator->raw_allocate(2 * kMiB);
  void* small = allocator->raw_allocate(256);
  static_cast<char*>(large)[2 * kMiB - 1] = 1;
  static_cast<char*>(small)[255] = 1;
  EXPECT_EQ(GetCachingCpuAllocatorStats().live_bytes - before.live_bytes, 2 * kMiB);
  allocator->raw_deallocate(small);
  allocator->raw_deallocate(large);
  EXPECT_EQ(GetCachingCpuAllocatorStats().live_bytes, before.live_bytes);
  // A bf16 linear layer (oneDNN) runs with the allocator installed.
  torch::Tensor x = torch::randn({4096, 64}).to(torch::kBFloat16);
  torch::Tensor w = torch::randn({64, 64}).to(torch::kBFloat16);
  EXPECT_EQ(torch::linear(x, w).size(1), 64);
}

TEST_F(CachingCpuAllocatorTest, FreedBlocksAboveTheCapAreUnmapped) {
  ReleaseCachedCpuBlocks();
  const CachingCpuAllocatorStats before = GetCachingCpuAllocatorStats();
  EXPECT_EQ(before.cached_bytes, 0u);
  {
    std::vector<torch::Tensor> many;
    for (int i = 0; i < 5; ++i) many.push_back(Filled(4 * kMiB, static_cast<float>(i)));
  }
  const CachingCpuAllocatorStats after = GetCachingCpuAllocatorStats();
  EXPECT_EQ(after.cached_bytes, 8 * kMiB);  // two of the five kept: the 8 MB cap
  EXPECT_EQ(after.unmapped_blocks - before.unmapped_blocks, 3u);
  ReleaseCachedCpuBlocks();
  EXPECT_EQ(GetCachingCpuAllocatorStats().cached_bytes, 0u);
}

// Blocks of a size no longer in use give way to the sizes in use: with the cap full of 4 MB
// blocks, a loop of 1 MB tensors (too small for a 4 MB block to serve) maps once, not every
// time (it did before the least recently freed blocks were evicted: 50 mappings here).
TEST_F(CachingCpuAllocatorTest, StaleBlocksGiveWayToTheSizesInUse) {
  ReleaseCachedCpuBlocks();
  {
    torch::Tensor a = Filled(4 * kMiB, 1.0f), b = Filled(4 * kMiB, 2.0f);
  }
  ASSERT_EQ(GetCachingCpuAllocatorStats().cached_bytes, 8 * kMiB);
  const uint64_t mapped_before = GetCachingCpuAllocatorStats().mapped_blocks;
  for (int i = 0; i < 50; ++i) {
    torch::Tensor t = Filled(kMiB, static_cast<float>(i));
    EXPECT_FLOAT_EQ(t[0].item<float>(), static_cast<float>(i));
  }
  const CachingCpuAllocatorStats s = GetCachingCpuAllocatorStats();
  EXPECT_EQ(s.mapped_blocks - mapped_before, 1u);
  EXPECT_LE(s.cached_bytes, 8 * kMiB);
  ReleaseCachedCpuBlocks();
}

TEST_F(CachingCpuAllocatorTest, StepsOfVaryingSizesStopMappingOnceTheirClassesAreCached) {
  ReleaseCachedCpuBlocks();
  std::mt19937 rng(7);
  std::uniform_int_distribution<size_t> size(kMiB, kMiB + kMiB / 2 - 1);  // classes 1, 1.25, 1.5 MB
  uint64_t mapped_after_warmup = 0;
  for (int step = 0; step < 400; ++step) {
    {
      torch::Tensor a = Filled(size(rng), 1.0f);
      torch::Tensor b = Filled(size(rng), 2.0f);
      EXPECT_FLOAT_EQ(b.max().item<float>(), 2.0f);
    }
    if (step == 99) mapped_after_warmup = GetCachingCpuAllocatorStats().mapped_blocks;
  }
  const CachingCpuAllocatorStats s = GetCachingCpuAllocatorStats();
  // Two live blocks of three classes (at most 7.5 MB) fit the 8 MB cap: once each class is
  // cached, every request is served from the cache.
  EXPECT_EQ(s.mapped_blocks, mapped_after_warmup);
  EXPECT_LE(s.cached_bytes, 8 * kMiB);
}

}  // namespace
}  // namespace wsnerf
