// SplitMix64 (Steele, Lea & Flood 2014): a well-mixed 64-bit hash of a counter, for seeding
// independent streams from (seed, index) pairs without keeping generator state.
#pragma once

#include <cstdint>

namespace bdrl {

// The generator's increment (2^64 / golden ratio).
inline constexpr uint64_t kSplitMix64Gamma = 0x9E3779B97F4A7C15ull;

// The output finaliser alone: a bijective mix of z.
constexpr uint64_t SplitMix64Finalize(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// One SplitMix64 step from state x: the finaliser of x + gamma.
constexpr uint64_t SplitMix64(uint64_t x) { return SplitMix64Finalize(x + kSplitMix64Gamma); }

}  // namespace bdrl
