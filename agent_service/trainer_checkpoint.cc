// Trainer checkpoints: the algorithm's tensors plus everything else a resumed run needs to go on
// exactly (normalisers, counters, random streams, returns, the replay buffer), in one
// named-tensor file (common/nn/serialize.h: atomic write, checksummed, all-or-nothing load).
#include <algorithm>
#include <cmath>

#include "agent_service/replay_tensors.h"
#include "agent_service/trainer.h"
#include "common/nn/serialize.h"

namespace bdrl::agent {
namespace {

// Everything but the algorithm's own tensors and the replay, exactly encoded.
struct TrainerTensors {
  nn::Matrix obs_norm, goal_norm, counters, rng, algorithm_rng, returns, successes;

  void Append(std::vector<nn::NamedTensor>* tensors) {
    tensors->push_back({"trainer.obs_normalizer_exact", &obs_norm});
    tensors->push_back({"trainer.goal_normalizer_exact", &goal_norm});
    tensors->push_back({"trainer.counters_exact", &counters});
    tensors->push_back({"trainer.rng", &rng});
    tensors->push_back({"trainer.algorithm_rng", &algorithm_rng});
    tensors->push_back({"trainer.returns", &returns});
    tensors->push_back({"trainer.successes", &successes});
  }
};

// Before the exact format: doubles as (hi, lo) float pairs, about 48 bits.
nn::Matrix LegacyPackDoubles(const std::vector<double>& values) {
  nn::Matrix m(1, static_cast<nn::Index>(2 * values.size()));
  for (size_t i = 0; i < values.size(); ++i) {
    const float hi = static_cast<float>(values[i]);
    m(0, static_cast<nn::Index>(2 * i)) = hi;
    m(0, static_cast<nn::Index>(2 * i + 1)) = static_cast<float>(values[i] - hi);
  }
  return m;
}

std::vector<double> LegacyUnpackDoubles(const nn::Matrix& m) {
  std::vector<double> values(static_cast<size_t>(m.cols() / 2));
  for (size_t i = 0; i < values.size(); ++i) {
    values[i] = static_cast<double>(m(0, static_cast<nn::Index>(2 * i))) +
                static_cast<double>(m(0, static_cast<nn::Index>(2 * i + 1)));
  }
  return values;
}

}  // namespace

void Trainer::SaveCheckpoint(const std::string& path) {
  std::vector<nn::NamedTensor> tensors = learner_->State();
  TrainerTensors t;
  t.obs_norm = nn::PackDoubles(obs_norm_.State());
  t.goal_norm = nn::PackDoubles(goal_norm_.State());
  t.counters =
      nn::PackWords({static_cast<uint64_t>(episodes_done_), static_cast<uint64_t>(env_steps_),
                     static_cast<uint64_t>(updates_), static_cast<uint64_t>(batches_)});
  t.rng = nn::PackRng(rng_);
  t.algorithm_rng = nn::PackRng(learner_->rng());
  t.returns = nn::PackDoubles(returns_);
  t.successes.resize(1, static_cast<nn::Index>(successes_.size()));
  for (size_t i = 0; i < successes_.size(); ++i) {
    t.successes(0, static_cast<nn::Index>(i)) = static_cast<float>(successes_[i]);
  }
  t.Append(&tensors);
  ReplayTensors replay;
  replay.Fill(learner_->replay());
  replay.Append(&tensors);
  nn::SaveTensors(path, tensors);
}

void Trainer::LoadCheckpoint(const std::string& path) {
  const std::vector<nn::TensorInfo> info = nn::ReadTensorInfo(path);
  if (nn::FindTensor(info, "trainer.rng") == nullptr) {
    LoadLegacyCheckpoint(path);
    return;
  }
  const nn::TensorInfo* replay_info = nn::FindTensor(info, "replay.obs");
  const nn::TensorInfo* returns_info = nn::FindTensor(info, "trainer.returns");
  if (replay_info == nullptr || returns_info == nullptr) {
    throw std::runtime_error(path + ": checkpoint lacks the replay or the returns");
  }
  std::vector<nn::NamedTensor> tensors = learner_->State();
  nn::Rng& algorithm_rng = learner_->rng();
  TrainerTensors t;
  t.obs_norm = nn::PackDoubles(obs_norm_.State());
  t.goal_norm = nn::PackDoubles(goal_norm_.State());
  t.counters = nn::PackWords({0, 0, 0, 0});
  t.rng = nn::PackRng(rng_);
  t.algorithm_rng = nn::PackRng(algorithm_rng);
  t.returns.resize(1, returns_info->cols);
  t.successes.resize(1, returns_info->cols / 4);
  t.Append(&tensors);
  ReplayTensors replay;
  replay.Resize(static_cast<int>(replay_info->rows), learner_->replay());
  replay.Append(&tensors);
  nn::LoadTensors(path, tensors);  // names and shapes checked against ours: all or nothing
  // Decode everything before applying any of it.
  const std::vector<double> obs_state = nn::UnpackDoubles(t.obs_norm);
  const std::vector<double> goal_state = nn::UnpackDoubles(t.goal_norm);
  const std::vector<uint64_t> counters = nn::UnpackWords(t.counters);
  nn::Rng rng, alg_rng;
  nn::UnpackRng(t.rng, &rng);
  nn::UnpackRng(t.algorithm_rng, &alg_rng);
  std::vector<double> returns = nn::UnpackDoubles(t.returns);
  if (static_cast<nn::Index>(returns.size()) != t.successes.cols()) {
    throw std::runtime_error(path + ": returns and successes differ in length");
  }
  learner_->LoadedState();
  obs_norm_.SetState(obs_state);
  goal_norm_.SetState(goal_state);
  episodes_done_ = static_cast<int64_t>(counters.at(0));
  env_steps_ = static_cast<int64_t>(counters.at(1));
  updates_ = static_cast<int64_t>(counters.at(2));
  batches_ = static_cast<int64_t>(counters.at(3));
  rng_ = rng;
  algorithm_rng = alg_rng;
  returns_ = std::move(returns);
  successes_.assign(returns_.size(), 0);
  for (size_t i = 0; i < successes_.size(); ++i) {
    successes_[i] = t.successes(0, static_cast<nn::Index>(i)) != 0.0f ? 1 : 0;
  }
  replay.StoreInto(&learner_->replay());
}

void Trainer::LoadLegacyCheckpoint(const std::string& path) {
  std::vector<nn::NamedTensor> tensors = learner_->State();
  nn::Matrix obs = LegacyPackDoubles(obs_norm_.State());
  nn::Matrix goal = LegacyPackDoubles(goal_norm_.State());
  nn::Matrix counters = LegacyPackDoubles({0, 0, 0, 0});
  tensors.push_back({"trainer.obs_normalizer", &obs});
  tensors.push_back({"trainer.goal_normalizer", &goal});
  tensors.push_back({"trainer.counters", &counters});
  nn::LoadTensors(path, tensors);  // all or nothing
  learner_->LoadedState();
  obs_norm_.SetState(LegacyUnpackDoubles(obs));
  goal_norm_.SetState(LegacyUnpackDoubles(goal));
  const std::vector<double> c = LegacyUnpackDoubles(counters);
  episodes_done_ = std::llround(c[0]);
  env_steps_ = std::llround(c[1]);
  updates_ = std::llround(c[2]);
  batches_ = std::llround(c[3]);
  // No replay and no streams in this format: the replay starts empty, exploration anew.
  rng_.seed(static_cast<uint64_t>(config_.seed) * 0x9E3779B97F4A7C15ull + 17 +
            static_cast<uint64_t>(episodes_done_));
}

}  // namespace bdrl::agent
