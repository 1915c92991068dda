// Counting replacements of the global allocation functions, for tests that prove a hot path
// allocates nothing. Include in exactly one source file of a test binary (each test is its own
// binary); read the count with bdrl::testing::Allocations().
#pragma once

#include <atomic>
#include <cstdlib>
#include <new>

namespace bdrl::testing {
inline std::atomic<long> g_allocations{0};
inline long Allocations() { return g_allocations.load(std::memory_order_relaxed); }
// True when the replacement below is the one in use (so a zero count means something).
inline bool CountsAllocations() {
  const long before = Allocations();
  void* volatile p = ::operator new(16);  // a direct call cannot be elided
  ::operator delete(p);
  return Allocations() > before;
}
}  // namespace bdrl::testing

// They pair malloc with free by design; GCC's inliner mistakes that for a new/free mismatch.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void* operator new(std::size_t size) {
  bdrl::testing::g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
