// ReplayTensors: an EpisodeReplayBuffer as four checkpoint tensors (five with per-step
// bonuses), one row per stored episode, oldest first. Storing the rows back in order gives a buffer
// that samples exactly as the saved one (EpisodeReplayBuffer::Clear), so a resumed trainer draws
// the same batches.
#pragma once

#include <string>
#include <vector>

#include "common/nn/tensor.h"
#include "rl/replay_buffer.h"

namespace bdrl::rl {

struct ReplayTensors {
  nn::Matrix obs, achieved, goal, action;
  nn::Matrix bonus;  // episodes x T when the buffer keeps bonuses; else 0 x 0, not saved

  /// Shapes for `episodes` rows of `b`'s sizes (before a load).
  void Resize(int episodes, const EpisodeReplayBuffer& b);
  /// Copies every episode of `b` (before a save).
  void Fill(const EpisodeReplayBuffer& b);
  /// Clears `b`, then stores the rows in order.
  void StoreInto(EpisodeReplayBuffer* b) const;
  /// Frees the rows (they duplicate the buffer between checkpoints).
  void Release();
  /// Appends the tensors as prefix + "obs", "achieved", "goal", "action" (and "bonus").
  void Append(std::vector<nn::NamedTensor>* tensors, const std::string& prefix = "replay.");
};

}  // namespace bdrl::rl
