#pragma once
// Replaces the global allocation functions for a test binary and counts the
// calls made while `alloc_count::armed` is set. Include it in exactly one source
// file of a binary (the no-allocation tests of the real-time code).

// The replacement operators below pair malloc/free by design.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

#include <atomic>
#include <cstdlib>
#include <new>

namespace alloc_count {
inline std::atomic<bool> armed{false};
inline std::atomic<long> allocations{0};
}  // namespace alloc_count

void* operator new(std::size_t n) {
  if (alloc_count::armed.load(std::memory_order_relaxed)) alloc_count::allocations.fetch_add(1);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  return operator new(n);
}
void* operator new(std::size_t n, std::align_val_t a) {
  if (alloc_count::armed.load(std::memory_order_relaxed)) alloc_count::allocations.fetch_add(1);
  const auto al = static_cast<std::size_t>(a);
  if (void* p = std::aligned_alloc(al, (n + al - 1) & ~(al - 1))) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}
