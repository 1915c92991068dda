// Running mean/std normaliser of one input group (observations or goals), as in baselines'
// normalizer.py: raw values clipped to +-clip_obs, std = sqrt(max(eps^2, var)), normalised
// values clipped to +-clip_range. Observations and goals get separate instances, each with its own
// statistics.
#pragma once

#include <cstdint>
#include <vector>

namespace bdrl::rl {

class ObservationNormalizer {
 public:
  explicit ObservationNormalizer(int dim, double eps = 0.01, double clip_range = 5.0,
                                 double clip_obs = 200.0);

  int dim() const { return dim_; }
  // Accumulates `n` rows of `dim` values (row-major).
  void Update(const float* rows, int n);
  // Recomputes mean and std from the accumulated sums (call after the Updates of an episode).
  void Recompute();
  // out = clip((clip(x, +-clip_obs) - mean) / std, +-clip_range) for n rows.
  void Normalize(const float* rows, int n, float* out) const;

  const std::vector<double>& mean() const { return mean_; }
  const std::vector<double>& std() const { return std_; }
  int64_t count() const { return count_; }

  // Flat state for checkpoints: [count, sum..., sumsq..., mean..., std...].
  std::vector<double> State() const;
  void SetState(const std::vector<double>& state);  // throws std::invalid_argument on bad size

 private:
  int dim_;
  double eps_, clip_range_, clip_obs_;
  int64_t count_ = 0;
  std::vector<double> sum_, sumsq_, mean_, std_;
};

}  // namespace bdrl::rl
