// Counts heap allocations in a test binary (Drake's LimitMalloc idea): including this header (in
// exactly one translation unit of the binary) interposes glibc's malloc family, so operator new
// (libstdc++ calls malloc) and OpenCV's cv::fastMalloc (posix_memalign) are both seen.
//
//   tp::testing::MallocCounter counter;   // counts while alive
//   matcher.Compute(...);
//   EXPECT_EQ(counter.count(), 0);
#pragma once

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdint>

namespace tp::testing {
inline std::atomic<bool> g_count_allocations{false};
inline std::atomic<int64_t> g_allocations{0};
inline void (*g_on_allocation)() = nullptr;
inline void CountAllocation() {
  if (g_on_allocation && g_count_allocations.load(std::memory_order_relaxed)) g_on_allocation();
  if (g_count_allocations.load(std::memory_order_relaxed))
    g_allocations.fetch_add(1, std::memory_order_relaxed);
}

class MallocCounter {
 public:
  MallocCounter() {
    g_allocations = 0;
    g_count_allocations = true;
  }
  ~MallocCounter() { g_count_allocations = false; }
  int64_t count() const { return g_allocations.load(); }
};
}  // namespace tp::testing

// glibc's own entry points (reserved names by design: they are what the interposers call).
// NOLINTBEGIN(bugprone-reserved-identifier)
extern "C" {
void* __libc_malloc(size_t n);
void* __libc_calloc(size_t n, size_t size);
void* __libc_realloc(void* p, size_t n);
void* __libc_memalign(size_t alignment, size_t n);
void __libc_free(void* p);
// NOLINTEND(bugprone-reserved-identifier)

void* malloc(size_t n) {
  tp::testing::CountAllocation();
  return __libc_malloc(n);
}
void* calloc(size_t n, size_t size) {
  tp::testing::CountAllocation();
  return __libc_calloc(n, size);
}
void* realloc(void* p, size_t n) {
  tp::testing::CountAllocation();
  return __libc_realloc(p, n);
}
void* memalign(size_t alignment, size_t n) {
  tp::testing::CountAllocation();
  return __libc_memalign(alignment, n);
}
void* aligned_alloc(size_t alignment, size_t n) {
  tp::testing::CountAllocation();
  return __libc_memalign(alignment, n);
}
int posix_memalign(void** out, size_t alignment, size_t n) {
  tp::testing::CountAllocation();
  void* p = __libc_memalign(alignment, n);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
void free(void* p) { __libc_free(p); }
}  // extern "C"
