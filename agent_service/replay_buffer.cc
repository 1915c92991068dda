#include "agent_service/replay_buffer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace bdrl::agent {

void FetchSparseReward(const float* achieved, const float* goal, int n, int goal_dim,
                       float* reward) {
  for (int i = 0; i < n; ++i) {
    double d2 = 0.0;
    for (int k = 0; k < goal_dim; ++k) {
      const double d = static_cast<double>(achieved[i * goal_dim + k]) - goal[i * goal_dim + k];
      d2 += d * d;
    }
    reward[i] = std::sqrt(d2) > 0.05 ? -1.0f : 0.0f;  // spec section 1: -(d > 0.05)
  }
}

EpisodeReplayBuffer::EpisodeReplayBuffer(int64_t capacity_transitions, int num_steps, int obs_dim,
                                         int goal_dim, int action_dim, RewardFunction reward)
    : capacity_(static_cast<int>(std::max<int64_t>(1, capacity_transitions / num_steps))),
      num_steps_(num_steps),
      obs_dim_(obs_dim),
      goal_dim_(goal_dim),
      action_dim_(action_dim),
      reward_(std::move(reward)) {
  const size_t c = static_cast<size_t>(capacity_);
  const size_t states = static_cast<size_t>(num_steps + 1);
  obs_.resize(c * states * static_cast<size_t>(obs_dim));
  achieved_.resize(c * states * static_cast<size_t>(goal_dim));
  goal_.resize(c * static_cast<size_t>(goal_dim));
  action_.resize(c * static_cast<size_t>(num_steps * action_dim));
}

void EpisodeReplayBuffer::Store(const Episode& e) {
  const size_t states = static_cast<size_t>(num_steps_ + 1);
  if (e.num_steps != num_steps_ || e.obs.size() != states * static_cast<size_t>(obs_dim_) ||
      e.achieved.size() != states * static_cast<size_t>(goal_dim_) ||
      e.goal.size() != static_cast<size_t>(goal_dim_) ||
      e.action.size() != static_cast<size_t>(num_steps_ * action_dim_)) {
    throw std::invalid_argument("EpisodeReplayBuffer::Store: episode of " +
                                std::to_string(e.num_steps) + " steps has the wrong sizes");
  }
  const size_t s = static_cast<size_t>(head_);
  std::copy(e.obs.begin(), e.obs.end(), obs_.begin() + static_cast<long>(s * e.obs.size()));
  std::copy(e.achieved.begin(), e.achieved.end(),
            achieved_.begin() + static_cast<long>(s * e.achieved.size()));
  std::copy(e.goal.begin(), e.goal.end(), goal_.begin() + static_cast<long>(s * e.goal.size()));
  std::copy(e.action.begin(), e.action.end(),
            action_.begin() + static_cast<long>(s * e.action.size()));
  head_ = (head_ + 1) % capacity_;
  size_ = std::min(size_ + 1, capacity_);
}

int EpisodeReplayBuffer::FutureIndex(int t, int num_steps, double u) {
  return std::min(t + 1 + static_cast<int>(std::floor(u * (num_steps - t))), num_steps);
}

void EpisodeReplayBuffer::Sample(int batch_size, double future_p, std::mt19937_64& rng,
                                 TransitionBatch* out) const {
  if (size_ == 0) throw std::logic_error("EpisodeReplayBuffer::Sample on an empty buffer");
  const size_t n = static_cast<size_t>(batch_size);
  out->size = batch_size;
  out->obs.resize(n * static_cast<size_t>(obs_dim_));
  out->next_obs.resize(n * static_cast<size_t>(obs_dim_));
  out->goal.resize(n * static_cast<size_t>(goal_dim_));
  out->action.resize(n * static_cast<size_t>(action_dim_));
  out->reward.resize(n);
  std::uniform_int_distribution<int> pick_episode(0, size_ - 1);
  std::uniform_int_distribution<int> pick_t(0, num_steps_ - 1);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const int states = num_steps_ + 1;
  std::vector<float>& next_ag = next_achieved_;  // ag_{t+1} of each row, for the reward
  next_ag.resize(n * static_cast<size_t>(goal_dim_));
  for (int i = 0; i < batch_size; ++i) {
    const int e = Slot(pick_episode(rng));
    const int t = pick_t(rng);
    const float* obs = &obs_[static_cast<size_t>((e * states + t) * obs_dim_)];
    std::memcpy(&out->obs[static_cast<size_t>(i * obs_dim_)], obs, sizeof(float) * obs_dim_);
    std::memcpy(&out->next_obs[static_cast<size_t>(i * obs_dim_)], obs + obs_dim_,
                sizeof(float) * obs_dim_);
    std::memcpy(&out->action[static_cast<size_t>(i * action_dim_)],
                &action_[static_cast<size_t>((e * num_steps_ + t) * action_dim_)],
                sizeof(float) * action_dim_);
    const float* ag = &achieved_[static_cast<size_t>(e * states * goal_dim_)];
    std::memcpy(&next_ag[static_cast<size_t>(i * goal_dim_)], ag + (t + 1) * goal_dim_,
                sizeof(float) * goal_dim_);
    const float* goal = &goal_[static_cast<size_t>(e * goal_dim_)];
    if (u01(rng) < future_p) goal = ag + FutureIndex(t, num_steps_, u01(rng)) * goal_dim_;
    std::memcpy(&out->goal[static_cast<size_t>(i * goal_dim_)], goal, sizeof(float) * goal_dim_);
  }
  reward_(next_ag.data(), out->goal.data(), batch_size, goal_dim_, out->reward.data());
}

void EpisodeReplayBuffer::RelabelledInputs(const Episode& e, double future_p, std::mt19937_64& rng,
                                           std::vector<float>* obs,
                                           std::vector<float>* goal) const {
  obs->assign(e.obs.begin(), e.obs.begin() + num_steps_ * obs_dim_);
  goal->resize(static_cast<size_t>(num_steps_ * goal_dim_));
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  for (int t = 0; t < num_steps_; ++t) {
    const float* g = e.goal.data();
    if (u01(rng) < future_p)
      g = &e.achieved[static_cast<size_t>(FutureIndex(t, num_steps_, u01(rng)) * goal_dim_)];
    std::copy(g, g + goal_dim_, goal->begin() + t * goal_dim_);
  }
}

Episode EpisodeReplayBuffer::GetEpisode(int i) const {
  const int s = Slot(i);
  const size_t states = static_cast<size_t>(num_steps_ + 1);
  Episode e;
  e.num_steps = num_steps_;
  auto slice = [](const std::vector<float>& v, size_t slot, size_t len) {
    return std::vector<float>(v.begin() + static_cast<long>(slot * len),
                              v.begin() + static_cast<long>((slot + 1) * len));
  };
  const size_t slot = static_cast<size_t>(s);
  e.obs = slice(obs_, slot, states * static_cast<size_t>(obs_dim_));
  e.achieved = slice(achieved_, slot, states * static_cast<size_t>(goal_dim_));
  e.goal = slice(goal_, slot, static_cast<size_t>(goal_dim_));
  e.action = slice(action_, slot, static_cast<size_t>(num_steps_ * action_dim_));
  return e;
}

}  // namespace bdrl::agent
