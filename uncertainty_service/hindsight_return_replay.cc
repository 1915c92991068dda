#include "uncertainty_service/hindsight_return_replay.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>

namespace bdrl::uncertainty {

using rl::DrawnTransition;

HindsightReturnReplay::HindsightReturnReplay(int64_t capacity_transitions, int num_steps,
                                             int obs_dim, int goal_dim, int action_dim, float gamma,
                                             rl::RewardFunction reward)
    : episodes_(capacity_transitions, num_steps, obs_dim, goal_dim, action_dim, reward),
      gamma_(gamma),
      reward_(std::move(reward)) {}

void HindsightReturnReplay::Store(const rl::Episode& e) { episodes_.Store(e); }

float HindsightReturnReplay::ReturnToGo(const float* achieved, const float* goal, int t) const {
  const int goal_dim = episodes_.goal_dim();
  const int n = episodes_.num_steps() - t;  // rewards r_t .. r_{T-1}, from ag_{t+1} .. ag_T
  goal_rows_.resize(static_cast<size_t>(n * goal_dim));
  rewards_.resize(static_cast<size_t>(n));
  for (int j = 0; j < n; ++j) {
    std::memcpy(&goal_rows_[static_cast<size_t>(j * goal_dim)], goal, sizeof(float) * goal_dim);
  }
  reward_(achieved + (t + 1) * goal_dim, goal_rows_.data(), n, goal_dim, rewards_.data());
  double g = 0.0;
  for (int j = n - 1; j >= 0; --j) g = rewards_[static_cast<size_t>(j)] + gamma_ * g;
  return static_cast<float>(g);
}

void HindsightReturnReplay::Sample(int batch_size, double future_p, std::mt19937_64& rng,
                                   ReturnBatch* out) const {
  if (num_episodes() == 0) {
    throw std::logic_error("HindsightReturnReplay::Sample on an empty buffer");
  }
  const size_t n = static_cast<size_t>(batch_size), od = static_cast<size_t>(obs_dim()),
               gd = static_cast<size_t>(goal_dim()), ad = static_cast<size_t>(action_dim());
  out->size = batch_size;
  out->obs.resize(n * od);
  out->next_obs.resize(n * od);
  out->goal.resize(n * gd);
  out->action.resize(n * ad);
  out->prev_action.resize(n * ad);
  out->reward.resize(n);
  out->return_to_go.resize(n);
  next_achieved_.resize(n * gd);
  for (size_t i = 0; i < n; ++i) {
    const DrawnTransition d = episodes_.Draw(future_p, rng);  // the agent's draws, in its order
    const float* obs = episodes_.obs_row(d.slot, d.t);
    std::memcpy(&out->obs[i * od], obs, sizeof(float) * od);
    std::memcpy(&out->next_obs[i * od], obs + od, sizeof(float) * od);
    std::memcpy(&out->action[i * ad], episodes_.action_row(d.slot, d.t), sizeof(float) * ad);
    if (d.t == 0) {
      std::fill_n(&out->prev_action[i * ad], ad, 0.0f);
    } else {
      std::memcpy(&out->prev_action[i * ad], episodes_.action_row(d.slot, d.t - 1),
                  sizeof(float) * ad);
    }
    const float* ag = episodes_.achieved_rows(d.slot);
    std::memcpy(&next_achieved_[i * gd], ag + (d.t + 1) * goal_dim(), sizeof(float) * gd);
    const float* goal = episodes_.goal_of(d);
    std::memcpy(&out->goal[i * gd], goal, sizeof(float) * gd);
    out->return_to_go[i] = ReturnToGo(ag, goal, d.t);
  }
  reward_(next_achieved_.data(), out->goal.data(), batch_size, goal_dim(), out->reward.data());
}

void HindsightReturnReplay::RelabelledInputs(const rl::Episode& e, double future_p,
                                             std::mt19937_64& rng, std::vector<float>* obs,
                                             std::vector<float>* goal) const {
  episodes_.RelabelledInputs(e, future_p, rng, obs, goal);
}

}  // namespace bdrl::uncertainty
