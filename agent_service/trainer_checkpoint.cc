// Trainer checkpoints: the algorithm's tensors plus the normalisers and counters, in one
// named-tensor file (common/nn/serialize.h: atomic write, checksummed, all-or-nothing load).
#include <cmath>

#include "agent_service/trainer.h"
#include "common/nn/serialize.h"

namespace bdrl::agent {
namespace {

// Doubles travel as (hi, lo) float pairs: hi = float(x), lo = float(x - hi), about 48 bits.
nn::Matrix PackDoubles(const std::vector<double>& values) {
  nn::Matrix m(1, static_cast<nn::Index>(2 * values.size()));
  for (size_t i = 0; i < values.size(); ++i) {
    const float hi = static_cast<float>(values[i]);
    m(0, static_cast<nn::Index>(2 * i)) = hi;
    m(0, static_cast<nn::Index>(2 * i + 1)) = static_cast<float>(values[i] - hi);
  }
  return m;
}

std::vector<double> UnpackDoubles(const nn::Matrix& m) {
  std::vector<double> values(static_cast<size_t>(m.cols() / 2));
  for (size_t i = 0; i < values.size(); ++i) {
    values[i] = static_cast<double>(m(0, static_cast<nn::Index>(2 * i))) +
                static_cast<double>(m(0, static_cast<nn::Index>(2 * i + 1)));
  }
  return values;
}

}  // namespace

void Trainer::SaveCheckpoint(const std::string& path) {
  std::vector<nn::NamedTensor> tensors = off_policy_ ? off_policy_->State() : on_policy_->State();
  nn::Matrix obs = PackDoubles(obs_norm_.State());
  nn::Matrix goal = PackDoubles(goal_norm_.State());
  nn::Matrix counters =
      PackDoubles({static_cast<double>(episodes_done_), static_cast<double>(env_steps_),
                   static_cast<double>(updates_), static_cast<double>(batches_)});
  tensors.push_back({"trainer.obs_normalizer", &obs});
  tensors.push_back({"trainer.goal_normalizer", &goal});
  tensors.push_back({"trainer.counters", &counters});
  nn::SaveTensors(path, tensors);
}

void Trainer::LoadCheckpoint(const std::string& path) {
  std::vector<nn::NamedTensor> tensors = off_policy_ ? off_policy_->State() : on_policy_->State();
  nn::Matrix obs = PackDoubles(obs_norm_.State());
  nn::Matrix goal = PackDoubles(goal_norm_.State());
  nn::Matrix counters = PackDoubles({0, 0, 0, 0});
  tensors.push_back({"trainer.obs_normalizer", &obs});
  tensors.push_back({"trainer.goal_normalizer", &goal});
  tensors.push_back({"trainer.counters", &counters});
  nn::LoadTensors(path, tensors);  // all or nothing
  if (off_policy_) off_policy_->LoadedState();
  if (on_policy_) on_policy_->LoadedState();
  obs_norm_.SetState(UnpackDoubles(obs));
  goal_norm_.SetState(UnpackDoubles(goal));
  const std::vector<double> c = UnpackDoubles(counters);
  episodes_done_ = std::llround(c[0]);
  env_steps_ = std::llround(c[1]);
  updates_ = std::llround(c[2]);
  batches_ = std::llround(c[3]);
  // The replay buffer starts empty and the exploration stream continues from a fresh seed.
  rng_.seed(static_cast<uint64_t>(config_.seed) * 0x9E3779B97F4A7C15ull + 17 +
            static_cast<uint64_t>(episodes_done_));
}

}  // namespace bdrl::agent
