#include "rl/normalizer.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace bdrl::rl {

ObservationNormalizer::ObservationNormalizer(int dim, double eps, double clip_range,
                                             double clip_obs)
    : dim_(dim),
      eps_(eps),
      clip_range_(clip_range),
      clip_obs_(clip_obs),
      sum_(static_cast<size_t>(dim), 0.0),
      sumsq_(static_cast<size_t>(dim), 0.0),
      mean_(static_cast<size_t>(dim), 0.0),
      std_(static_cast<size_t>(dim), 1.0) {}

void ObservationNormalizer::Update(const float* rows, int n) {
  for (int r = 0; r < n; ++r) {
    for (int j = 0; j < dim_; ++j) {
      const double x = std::clamp(static_cast<double>(rows[r * dim_ + j]), -clip_obs_, clip_obs_);
      sum_[static_cast<size_t>(j)] += x;
      sumsq_[static_cast<size_t>(j)] += x * x;
    }
  }
  count_ += n;
}

void ObservationNormalizer::Recompute() {
  if (count_ == 0) return;
  const double n = static_cast<double>(count_);
  for (size_t j = 0; j < mean_.size(); ++j) {
    mean_[j] = sum_[j] / n;
    const double var = std::max(sumsq_[j] / n - mean_[j] * mean_[j], 0.0);
    std_[j] = std::sqrt(std::max(eps_ * eps_, var));
  }
}

void ObservationNormalizer::Normalize(const float* rows, int n, float* out) const {
  for (int r = 0; r < n; ++r) {
    for (int j = 0; j < dim_; ++j) {
      const size_t k = static_cast<size_t>(j);
      const double x = std::clamp(static_cast<double>(rows[r * dim_ + j]), -clip_obs_, clip_obs_);
      out[r * dim_ + j] =
          static_cast<float>(std::clamp((x - mean_[k]) / std_[k], -clip_range_, clip_range_));
    }
  }
}

std::vector<double> ObservationNormalizer::State() const {
  std::vector<double> state = {static_cast<double>(count_)};
  for (const auto* v : {&sum_, &sumsq_, &mean_, &std_})
    state.insert(state.end(), v->begin(), v->end());
  return state;
}

void ObservationNormalizer::SetState(const std::vector<double>& state) {
  if (state.size() != static_cast<size_t>(1 + 4 * dim_)) {
    throw std::invalid_argument("normaliser state has " + std::to_string(state.size()) +
                                " values, expected " + std::to_string(1 + 4 * dim_));
  }
  count_ = static_cast<int64_t>(state[0]);
  auto it = state.begin() + 1;
  for (auto* v : {&sum_, &sumsq_, &mean_, &std_}) {
    std::copy(it, it + dim_, v->begin());
    it += dim_;
  }
}

}  // namespace bdrl::rl
