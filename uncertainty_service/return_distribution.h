// Categorical return distributions on n bins evenly spaced on [v_min, v_max]
// (default n = 51 on [-1/(1-gamma), 0]). Rows of probabilities are plain float arrays.
#pragma once

namespace bdrl::uncertainty {

class ReturnSupport {
 public:
  /// @throws std::invalid_argument if num_bins < 2 or v_min >= v_max.
  ReturnSupport(int num_bins, float v_min, float v_max);
  /// The return support: num_bins on [-1/(1-gamma), 0].
  static ReturnSupport ForDiscount(int num_bins, float gamma);

  int num_bins() const { return num_bins_; }
  float v_min() const { return v_min_; }
  float v_max() const { return v_max_; }
  float bin(int i) const { return v_min_ + static_cast<float>(i) * spacing_; }

  /// Two-hot projection of a scalar return g (clipped to the support) onto its two nearest bins.
  void TwoHot(float g, float* probs) const;
  /// E[G] = sum_i p_i z_i.
  float Expectation(const float* probs) const;

 private:
  int num_bins_;
  float v_min_, v_max_, spacing_;
};

/// Eq. 10: KL(E || R) = sum_i E(i) log(E(i) / R(i)), both floored at `floor` before the log.
double KlDivergence(const float* e, const float* r, int n, double floor = 1e-6);

}  // namespace bdrl::uncertainty
