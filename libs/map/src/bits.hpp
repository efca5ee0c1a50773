#pragma once
// Small bit helpers shared by the occupancy map and the planning map builder.

#include <cstdint>

namespace tn::map::detail {

/// Set bits of x. std::popcount is a libgcc call on baseline x86-64 (no POPCNT); this inlines.
inline int popcount64(std::uint64_t x) {
#if defined(__POPCNT__) || !defined(__x86_64__)
  return __builtin_popcountll(x);
#else
  x = x - ((x >> 1) & 0x5555555555555555ull);
  x = (x & 0x3333333333333333ull) + ((x >> 2) & 0x3333333333333333ull);
  x = (x + (x >> 4)) & 0x0f0f0f0f0f0f0f0full;
  return static_cast<int>((x * 0x0101010101010101ull) >> 56);
#endif
}

}  // namespace tn::map::detail
