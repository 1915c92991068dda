#pragma once

// Deterministic random numbers: every draw in bdrl::nn comes from a caller-owned, seeded
// std::mt19937_64. The mt19937_64 sequence is fixed by the C++ standard and the conversions
// below are our own (not std::*_distribution, whose output differs between libraries), so a
// seed gives the same numbers on every platform.

#include <cstdint>
#include <random>

namespace bdrl::nn {

using Rng = std::mt19937_64;

/// Uniform float in [0, 1) with 24 random bits.
inline float UniformFloat(Rng& rng) {
  return static_cast<float>(rng() >> 40) * (1.0f / 16777216.0f);
}

/// Uniform float in [lo, hi).
inline float Uniform(Rng& rng, float lo, float hi) { return lo + (hi - lo) * UniformFloat(rng); }

/// Standard normal sample (Box-Muller, one value per call; double inside for accuracy).
double StandardNormal(Rng& rng);

}  // namespace bdrl::nn
