// ReferenceTracker: the reference-state diagnostic of BAYES_TRAIN. It keeps fixed states from
// the first episodes seen (every stride-th step, up to `capacity`) and reports Eq. 8's U_model
// averaged over them, normalised with the trainer's current statistics. Unlike the per-step
// U_model, which follows the agent into new states, this isolates how B_phi's epistemic
// uncertainty shrinks as it trains on them. Not thread-safe: the owner serialises access
// (UncertaintyServer's training lock).
#pragma once

#include <cstdint>
#include <vector>

#include "common/nn/rng.h"
#include "common/nn/serialize.h"
#include "common/nn/tensor.h"
#include "rl/replay_buffer.h"
#include "uncertainty_service/bayesian_network.h"
#include "uncertainty_service/bayesian_trainer.h"

namespace bdrl::uncertainty {

struct ReferenceTrackerConfig {
  int obs_dim = 10;
  int goal_dim = 3;
  int action_dim = 4;
  int capacity = 128;   // states kept
  int stride = 4;       // keep every stride-th step of an episode (< 1: every step)
  int mc_samples = 20;  // T dropout samples per state
};

class ReferenceTracker {
 public:
  /// `seed` seeds the dropout masks of ModelUncertainty (one stream over the tracker's life).
  ReferenceTracker(const ReferenceTrackerConfig& config, uint64_t seed);

  /// Keeps the episode's states while there is room: observation, the episode's goal and the
  /// action before the step (zeros at t = 0).
  void Keep(const rl::Episode& episode);
  int num_states() const;
  /// Raw rows of the kept states (num_states() x obs_dim, x goal_dim, x action_dim).
  const std::vector<float>& obs() const { return obs_; }
  const std::vector<float>& goal() const { return goal_; }
  const std::vector<float>& prev_action() const { return prev_; }

  /// Eq. 8 averaged over the kept states, T masks each from this tracker's stream; 0 with no
  /// states. Runs `net` (its activations change, not its weights).
  double ModelUncertainty(BayesianNetwork& net, const BayesianTrainer& trainer);

  /// Appends the checkpoint tensors of the kept states and the stream to *tensors (`file`
  /// null: ours, to save; else the layout of that file, to load). Valid until the next call.
  void AppendCheckpointTensors(const std::vector<nn::TensorInfo>* file,
                               std::vector<nn::NamedTensor>* tensors);
  /// After LoadTensors filled them: decodes the loaded stream (@throws as nn::SetRngState;
  /// nothing is changed then) ...
  void DecodeLoaded();
  /// ... and, once the rest of the checkpoint decoded too, applies the loaded states.
  void ApplyLoaded();

 private:
  ReferenceTrackerConfig config_;
  std::vector<float> obs_, goal_, prev_;  // raw rows
  nn::Matrix x_, rows_, mean_;
  nn::Rng rng_;
  nn::Matrix obs_state_, goal_state_, prev_state_;  // checkpoint copies
  std::vector<uint64_t> rng_state_;
  nn::Rng loaded_rng_;
};

}  // namespace bdrl::uncertainty
