#include "uncertainty_service/reference_tracker.h"

#include <algorithm>

#include "uncertainty_service/uncertainty_estimator.h"

namespace bdrl::uncertainty {

ReferenceTracker::ReferenceTracker(const ReferenceTrackerConfig& config, uint64_t seed)
    : config_(config), rng_(seed) {}

int ReferenceTracker::num_states() const {
  return static_cast<int>(goal_.size()) / config_.goal_dim;
}

void ReferenceTracker::Keep(const rl::Episode& e) {
  const int od = config_.obs_dim, gd = config_.goal_dim;
  const int k = config_.action_dim, stride = std::max(1, config_.stride);
  for (int t = 0; t < e.num_steps; t += stride) {
    if (static_cast<int>(goal_.size()) >= config_.capacity * gd) return;
    obs_.insert(obs_.end(), e.obs.begin() + t * od, e.obs.begin() + (t + 1) * od);
    goal_.insert(goal_.end(), e.goal.begin(), e.goal.end());
    for (int j = 0; j < k; ++j) {
      prev_.push_back(t == 0 ? 0.0f : e.action[static_cast<size_t>((t - 1) * k + j)]);
    }
  }
}

double ReferenceTracker::ModelUncertainty(BayesianNetwork& net, const BayesianTrainer& trainer) {
  const int n = num_states();
  if (n == 0) return 0.0;
  const int in = net.input_dim(), samples = config_.mc_samples;
  x_.resize(n, in);
  trainer.NormalizeInputs(obs_.data(), goal_.data(), prev_.data(), n, x_.data());
  // T dropout samples of every state as one batched pass, rows i * T + t (as Estimate).
  rows_.resize(static_cast<nn::Index>(n) * samples, in);
  for (int i = 0; i < n; ++i) {
    rows_.middleRows(static_cast<nn::Index>(i) * samples, samples).rowwise() = x_.row(i);
  }
  net.ForwardPolicy(rows_, rng_);
  const nn::ConstMatrixMap a = net.action();
  double total = 0.0;
  for (int i = 0; i < n; ++i) {
    total += uncertainty::ModelUncertainty(
        a.middleRows(static_cast<nn::Index>(i) * samples, samples), &mean_);
  }
  return total / n;
}

void ReferenceTracker::AppendCheckpointTensors(const std::vector<nn::TensorInfo>* file,
                                               std::vector<nn::NamedTensor>* tensors) {
  const int od = config_.obs_dim, gd = config_.goal_dim, k = config_.action_dim;
  int rows = num_states();
  if (file != nullptr) {
    // A file without them has another layout, which LoadTensors then rejects.
    const nn::TensorInfo* saved = nn::FindTensor(*file, "server.reference_obs");
    rows = saved != nullptr ? static_cast<int>(saved->shape.at(0)) : 0;
  }
  obs_state_.resize(rows, od);
  goal_state_.resize(rows, gd);
  prev_state_.resize(rows, k);
  if (file == nullptr) {
    std::copy(obs_.begin(), obs_.end(), obs_state_.data());
    std::copy(goal_.begin(), goal_.end(), goal_state_.data());
    std::copy(prev_.begin(), prev_.end(), prev_state_.data());
  }
  rng_state_ = nn::RngState(rng_);
  tensors->push_back({"server.reference_obs", &obs_state_});
  tensors->push_back({"server.reference_goal", &goal_state_});
  tensors->push_back({"server.reference_prev", &prev_state_});
  tensors->push_back(nn::NamedTensor::Uint64("server.reference_rng", &rng_state_));
}

void ReferenceTracker::DecodeLoaded() {
  loaded_rng_ = nn::Rng();
  nn::SetRngState(rng_state_, &loaded_rng_);
}

void ReferenceTracker::ApplyLoaded() {
  const auto assign = [](const nn::Matrix& m, std::vector<float>* v) {
    v->assign(m.data(), m.data() + m.size());
  };
  assign(obs_state_, &obs_);
  assign(goal_state_, &goal_);
  assign(prev_state_, &prev_);
  rng_ = loaded_rng_;
}

}  // namespace bdrl::uncertainty
