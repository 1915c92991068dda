#include "uncertainty_service/hindsight_return_replay.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <string>

namespace bdrl::uncertainty {

using agent::EpisodeReplayBuffer;

HindsightReturnReplay::HindsightReturnReplay(int64_t capacity_transitions, int num_steps,
                                             int obs_dim, int goal_dim, int action_dim, float gamma,
                                             agent::RewardFunction reward)
    : capacity_(static_cast<int>(std::max<int64_t>(1, capacity_transitions / num_steps))),
      num_steps_(num_steps),
      obs_dim_(obs_dim),
      goal_dim_(goal_dim),
      action_dim_(action_dim),
      gamma_(gamma),
      reward_(std::move(reward)) {
  if (num_steps < 1 || obs_dim < 1 || goal_dim < 1 || action_dim < 1) {
    throw std::invalid_argument("HindsightReturnReplay: dimensions must be positive");
  }
  const size_t c = static_cast<size_t>(capacity_), states = static_cast<size_t>(num_steps + 1);
  obs_.resize(c * states * static_cast<size_t>(obs_dim));
  achieved_.resize(c * states * static_cast<size_t>(goal_dim));
  goal_.resize(c * static_cast<size_t>(goal_dim));
  action_.resize(c * static_cast<size_t>(num_steps * action_dim));
}

void HindsightReturnReplay::Store(const agent::Episode& e) {
  const size_t states = static_cast<size_t>(num_steps_ + 1);
  if (e.num_steps != num_steps_ || e.obs.size() != states * static_cast<size_t>(obs_dim_) ||
      e.achieved.size() != states * static_cast<size_t>(goal_dim_) ||
      e.goal.size() != static_cast<size_t>(goal_dim_) ||
      e.action.size() != static_cast<size_t>(num_steps_ * action_dim_)) {
    throw std::invalid_argument("HindsightReturnReplay::Store: episode of " +
                                std::to_string(e.num_steps) + " steps has the wrong sizes");
  }
  const auto s = static_cast<long>(head_);
  std::copy(e.obs.begin(), e.obs.end(), obs_.begin() + s * static_cast<long>(e.obs.size()));
  std::copy(e.achieved.begin(), e.achieved.end(),
            achieved_.begin() + s * static_cast<long>(e.achieved.size()));
  std::copy(e.goal.begin(), e.goal.end(), goal_.begin() + s * static_cast<long>(e.goal.size()));
  std::copy(e.action.begin(), e.action.end(),
            action_.begin() + s * static_cast<long>(e.action.size()));
  head_ = (head_ + 1) % capacity_;
  size_ = std::min(size_ + 1, capacity_);
}

float HindsightReturnReplay::ReturnToGo(const float* achieved, const float* goal, int t) const {
  const int n = num_steps_ - t;  // rewards r_t .. r_{T-1}, from ag_{t+1} .. ag_T
  goal_rows_.resize(static_cast<size_t>(n * goal_dim_));
  rewards_.resize(static_cast<size_t>(n));
  for (int j = 0; j < n; ++j) {
    std::memcpy(&goal_rows_[static_cast<size_t>(j * goal_dim_)], goal, sizeof(float) * goal_dim_);
  }
  reward_(achieved + (t + 1) * goal_dim_, goal_rows_.data(), n, goal_dim_, rewards_.data());
  double g = 0.0;
  for (int j = n - 1; j >= 0; --j) g = rewards_[static_cast<size_t>(j)] + gamma_ * g;
  return static_cast<float>(g);
}

void HindsightReturnReplay::Sample(int batch_size, double future_p, std::mt19937_64& rng,
                                   ReturnBatch* out) const {
  if (size_ == 0) throw std::logic_error("HindsightReturnReplay::Sample on an empty buffer");
  const size_t n = static_cast<size_t>(batch_size);
  const size_t od = static_cast<size_t>(obs_dim_), gd = static_cast<size_t>(goal_dim_),
               ad = static_cast<size_t>(action_dim_);
  out->size = batch_size;
  out->obs.resize(n * od);
  out->goal.resize(n * gd);
  out->action.resize(n * ad);
  out->prev_action.resize(n * ad);
  out->reward.resize(n);
  out->return_to_go.resize(n);
  next_achieved_.resize(n * gd);
  // The agent's draws, in its order: episode, t, HER coin, HER index.
  std::uniform_int_distribution<int> pick_episode(0, size_ - 1);
  std::uniform_int_distribution<int> pick_t(0, num_steps_ - 1);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const int states = num_steps_ + 1;
  for (size_t i = 0; i < n; ++i) {
    const int e = Slot(pick_episode(rng));
    const int t = pick_t(rng);
    std::memcpy(&out->obs[i * od], &obs_[static_cast<size_t>((e * states + t) * obs_dim_)],
                sizeof(float) * od);
    const float* actions = &action_[static_cast<size_t>(e * num_steps_ * action_dim_)];
    std::memcpy(&out->action[i * ad], actions + t * action_dim_, sizeof(float) * ad);
    if (t == 0) {
      std::fill_n(&out->prev_action[i * ad], ad, 0.0f);
    } else {
      std::memcpy(&out->prev_action[i * ad], actions + (t - 1) * action_dim_, sizeof(float) * ad);
    }
    const float* ag = &achieved_[static_cast<size_t>(e * states * goal_dim_)];
    std::memcpy(&next_achieved_[i * gd], ag + (t + 1) * goal_dim_, sizeof(float) * gd);
    const float* goal = &goal_[static_cast<size_t>(e * goal_dim_)];
    if (u01(rng) < future_p) {
      goal = ag + EpisodeReplayBuffer::FutureIndex(t, num_steps_, u01(rng)) * goal_dim_;
    }
    std::memcpy(&out->goal[i * gd], goal, sizeof(float) * gd);
    out->return_to_go[i] = ReturnToGo(ag, goal, t);
  }
  reward_(next_achieved_.data(), out->goal.data(), batch_size, goal_dim_, out->reward.data());
}

void HindsightReturnReplay::RelabelledInputs(const agent::Episode& e, double future_p,
                                             std::mt19937_64& rng, std::vector<float>* obs,
                                             std::vector<float>* goal) const {
  obs->assign(e.obs.begin(), e.obs.begin() + num_steps_ * obs_dim_);
  goal->resize(static_cast<size_t>(num_steps_ * goal_dim_));
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  for (int t = 0; t < num_steps_; ++t) {
    const float* g = e.goal.data();
    if (u01(rng) < future_p) {
      g = &e.achieved[static_cast<size_t>(
          EpisodeReplayBuffer::FutureIndex(t, num_steps_, u01(rng)) * goal_dim_)];
    }
    std::copy(g, g + goal_dim_, goal->begin() + t * goal_dim_);
  }
}

}  // namespace bdrl::uncertainty
