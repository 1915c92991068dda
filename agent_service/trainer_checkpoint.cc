// Trainer checkpoints: the algorithm's tensors plus everything else a resumed run needs to go on
// exactly (normalisers, counters, random streams, returns, the replay buffer, the record count
// and timeline), in one named-tensor file (common/nn/serialize.h: atomic write, checksummed,
// all-or-nothing load).
#include <algorithm>

#include "agent_service/trainer.h"
#include "common/nn/serialize.h"
#include "rl/replay_tensors.h"

namespace bdrl::agent {
namespace {

// Everything but the algorithm's own entries and the replay, exactly encoded: staged copies, so
// that a load changes nothing until every entry decoded.
struct TrainerState {
  std::vector<uint64_t> obs_norm, goal_norm, returns;  // doubles as their bits
  std::vector<uint64_t> rng, algorithm_rng;
  int64_t episodes_done = 0, env_steps = 0, updates = 0, batches = 0;
  std::vector<int64_t> successes;  // 0 or 1 per return

  void Append(std::vector<nn::NamedTensor>* tensors) {
    tensors->push_back(nn::NamedTensor::Uint64("trainer.obs_normalizer", &obs_norm));
    tensors->push_back(nn::NamedTensor::Uint64("trainer.goal_normalizer", &goal_norm));
    tensors->push_back(nn::NamedTensor::Int64("trainer.episodes_done", &episodes_done));
    tensors->push_back(nn::NamedTensor::Int64("trainer.env_steps", &env_steps));
    tensors->push_back(nn::NamedTensor::Int64("trainer.updates", &updates));
    tensors->push_back(nn::NamedTensor::Int64("trainer.batches", &batches));
    tensors->push_back(nn::NamedTensor::Uint64("trainer.rng", &rng));
    tensors->push_back(nn::NamedTensor::Uint64("trainer.algorithm_rng", &algorithm_rng));
    tensors->push_back(nn::NamedTensor::Uint64("trainer.returns", &returns));
    tensors->push_back(nn::NamedTensor::Int64("trainer.successes", &successes));
  }
};

// The record entries come last and are optional on load: checkpoints written before records
// were numbered still resume.
constexpr const char* kRecordsEntry = "trainer.records";
constexpr const char* kTimelineEntry = "trainer.timeline";
constexpr const char* kEvaluationsEntry = "trainer.evaluations";

}  // namespace

void Trainer::SaveCheckpoint(const std::string& path) {
  std::vector<nn::NamedTensor> tensors = learner_->State();
  TrainerState t;
  t.obs_norm = nn::DoubleBits(obs_norm_.State());
  t.goal_norm = nn::DoubleBits(goal_norm_.State());
  t.episodes_done = episodes_done_;
  t.env_steps = env_steps_;
  t.updates = updates_;
  t.batches = batches_;
  t.rng = nn::RngState(rng_);
  t.algorithm_rng = nn::RngState(learner_->rng());
  t.returns = nn::DoubleBits(returns_);
  t.successes.assign(successes_.begin(), successes_.end());
  t.Append(&tensors);
  rl::ReplayTensors replay;
  replay.Fill(learner_->replay());
  replay.Append(&tensors);
  int64_t records = records_, timeline = timeline_;
  tensors.push_back(nn::NamedTensor::Int64(kRecordsEntry, &records));
  tensors.push_back(nn::NamedTensor::Int64(kTimelineEntry, &timeline));
  int64_t evaluations = evaluations_;
  tensors.push_back(nn::NamedTensor::Int64(kEvaluationsEntry, &evaluations));
  nn::SaveTensors(path, tensors);
}

void Trainer::LoadCheckpoint(const std::string& path) {
  const std::vector<nn::TensorInfo> info = nn::ReadTensorInfo(path);
  const nn::TensorInfo& replay_info =
      nn::RequireTensor(path, info, "replay.obs", nn::DType::kFloat32);
  const nn::TensorInfo& returns_info =
      nn::RequireTensor(path, info, "trainer.returns", nn::DType::kUint64);
  std::vector<nn::NamedTensor> tensors = learner_->State();
  nn::Rng& algorithm_rng = learner_->rng();
  TrainerState t;
  t.obs_norm = nn::DoubleBits(obs_norm_.State());
  t.goal_norm = nn::DoubleBits(goal_norm_.State());
  t.rng.resize(nn::kRngStateWords);
  t.algorithm_rng.resize(nn::kRngStateWords);
  t.returns.resize(returns_info.shape[0]);
  t.successes.resize(returns_info.shape[0]);
  t.Append(&tensors);
  rl::ReplayTensors replay;
  replay.Resize(static_cast<int>(replay_info.shape[0]), learner_->replay());
  replay.Append(&tensors);
  int64_t records = 0, timeline = 0;
  if (nn::FindTensor(info, kRecordsEntry) != nullptr) {
    tensors.push_back(nn::NamedTensor::Int64(kRecordsEntry, &records));
    tensors.push_back(nn::NamedTensor::Int64(kTimelineEntry, &timeline));
  }
  int64_t evaluations = 0;  // absent from older checkpoints
  if (nn::FindTensor(info, kEvaluationsEntry) != nullptr) {
    tensors.push_back(nn::NamedTensor::Int64(kEvaluationsEntry, &evaluations));
  }
  nn::LoadTensors(path, tensors);  // names, dtypes and shapes checked against ours
  // Decode everything before applying any of it.
  nn::Rng rng, alg_rng;
  nn::SetRngState(t.rng, &rng);
  nn::SetRngState(t.algorithm_rng, &alg_rng);
  const std::vector<double> obs_state = nn::DoublesFromBits(t.obs_norm);
  const std::vector<double> goal_state = nn::DoublesFromBits(t.goal_norm);
  std::vector<double> returns = nn::DoublesFromBits(t.returns);
  obs_norm_.SetState(obs_state);
  goal_norm_.SetState(goal_state);
  episodes_done_ = t.episodes_done;
  env_steps_ = t.env_steps;
  updates_ = t.updates;
  batches_ = t.batches;
  rng_ = rng;
  algorithm_rng = alg_rng;
  returns_ = std::move(returns);
  successes_.assign(t.successes.size(), 0);
  for (size_t i = 0; i < successes_.size(); ++i) successes_[i] = t.successes[i] != 0 ? 1 : 0;
  replay.StoreInto(&learner_->replay());
  records_ = records;
  evaluations_ = evaluations;
  timeline_ = timeline;
  timeline_start_ = records;
}

}  // namespace bdrl::agent
