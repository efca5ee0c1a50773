#pragma once
// Counts a test binary's heap allocations (Drake's LimitMalloc idea, in miniature) by replacing the
// global operator new / delete with malloc / free. Include it in exactly ONE translation unit of a
// test binary: the replacements are ordinary (non-inline) definitions, as the standard requires.
//
//   tn::test::allocations = 0;        // reset
//   tn::test::counting = true;        // (the default) count from here
//   ... code under test ...
//   EXPECT_EQ(tn::test::allocations.load(), 0);
#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace tn::test {
/// Calls of operator new / new[] while `counting` was true.
inline std::atomic<long> allocations{0};
/// Count only while true (default true; a test may switch it off around its set-up).
inline std::atomic<bool> counting{true};
}  // namespace tn::test

// The replacements pair malloc with free; GCC's heuristic cannot see that once new is inlined.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

void* operator new(std::size_t n) {
  if (tn::test::counting.load(std::memory_order_relaxed)) tn::test::allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
