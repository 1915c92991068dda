#include "uncertainty_service/return_distribution.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace bdrl::uncertainty {

ReturnSupport::ReturnSupport(int num_bins, float v_min, float v_max)
    : num_bins_(num_bins), v_min_(v_min), v_max_(v_max) {
  if (num_bins < 2) throw std::invalid_argument("ReturnSupport: need at least 2 bins");
  if (!(v_min < v_max)) throw std::invalid_argument("ReturnSupport: v_min must be < v_max");
  spacing_ = (v_max - v_min) / static_cast<float>(num_bins - 1);
}

ReturnSupport ReturnSupport::ForDiscount(int num_bins, float gamma) {
  if (!(gamma > 0.0f && gamma < 1.0f)) {
    throw std::invalid_argument("ReturnSupport: gamma must be in (0, 1)");
  }
  return ReturnSupport(num_bins, -1.0f / (1.0f - gamma), 0.0f);
}

void ReturnSupport::TwoHot(float g, float* probs) const {
  std::fill(probs, probs + num_bins_, 0.0f);
  const float x = (std::clamp(g, v_min_, v_max_) - v_min_) / spacing_;
  const int lo = std::min(static_cast<int>(std::floor(x)), num_bins_ - 2);
  const float frac = std::clamp(x - static_cast<float>(lo), 0.0f, 1.0f);
  probs[lo] = 1.0f - frac;
  probs[lo + 1] = frac;
}

float ReturnSupport::Expectation(const float* probs) const {
  float sum = 0.0f;
  for (int i = 0; i < num_bins_; ++i) sum += probs[i] * bin(i);
  return sum;
}

double KlDivergence(const float* e, const float* r, int n, double floor) {
  double kl = 0.0;
  for (int i = 0; i < n; ++i) {
    const double ei = std::max(static_cast<double>(e[i]), floor);
    const double ri = std::max(static_cast<double>(r[i]), floor);
    kl += ei * std::log(ei / ri);
  }
  // Flooring can push sum(E) slightly above 1; KL of distributions is never negative.
  return std::max(kl, 0.0);
}

}  // namespace bdrl::uncertainty
