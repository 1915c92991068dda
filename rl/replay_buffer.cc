#include "rl/replay_buffer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace bdrl::rl {

void FetchSparseReward(const float* achieved, const float* goal, int n, int goal_dim,
                       float* reward) {
  SparseGoalRewards(achieved, goal, n, goal_dim, reward);
}

void FetchDenseReward(const float* achieved, const float* goal, int n, int goal_dim,
                      float* reward) {
  DenseGoalRewards(achieved, goal, n, goal_dim, reward);
}

namespace {

// Whole episodes that fit in the capacity, after checking the dimensions (before dividing).
int EpisodeCapacity(int64_t capacity_transitions, int num_steps, int obs_dim, int goal_dim,
                    int action_dim) {
  if (num_steps < 1 || obs_dim < 1 || goal_dim < 1 || action_dim < 1) {
    throw std::invalid_argument("EpisodeReplayBuffer: dimensions must be positive");
  }
  return static_cast<int>(std::max<int64_t>(1, capacity_transitions / num_steps));
}

}  // namespace

double TrajectoryEnergy(const float* ag, int num_states, int goal_dim, double clip, double dt) {
  constexpr double kGravity = 9.81;  // unit mass: only the ranking of episodes matters
  double total = 0.0, previous = 0.0;
  for (int t = 1; t < num_states; ++t) {
    const float* now = ag + static_cast<size_t>(t * goal_dim);
    const float* before = now - goal_dim;
    double speed2 = 0.0;
    for (int k = 0; k < goal_dim; ++k) {
      const double v = (static_cast<double>(now[k]) - before[k]) / dt;
      speed2 += v * v;
    }
    const double potential = goal_dim == 3 ? kGravity * (static_cast<double>(now[2]) - ag[2]) : 0.0;
    const double energy = potential + 0.5 * speed2;
    // Only increases count: work done on the object (a falling object gains nothing).
    total += std::clamp(energy - previous, 0.0, clip);
    previous = energy;
  }
  return total;
}

EpisodeReplayBuffer::EpisodeReplayBuffer(int64_t capacity_transitions, int num_steps, int obs_dim,
                                         int goal_dim, int action_dim, RewardFunction reward)
    : capacity_(EpisodeCapacity(capacity_transitions, num_steps, obs_dim, goal_dim, action_dim)),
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
  energy_.assign(c, 0.0);
  energy_tree_.assign(c + 1, 0.0);
}

void EpisodeReplayBuffer::set_energy_priority(const EnergyPriority& p) {
  if (!(p.fraction >= 0.0 && p.fraction <= 1.0) || !(p.clip > 0.0) || !(p.dt > 0.0)) {
    throw std::invalid_argument(
        "EpisodeReplayBuffer: energy priority needs fraction in [0, 1], "
        "clip > 0 and dt > 0");
  }
  priority_ = p;
  for (int i = 0; i < size_; ++i) {
    SetEnergy(Slot(i),
              TrajectoryEnergy(achieved_rows(Slot(i)), num_steps_ + 1, goal_dim_, p.clip, p.dt));
  }
}

void EpisodeReplayBuffer::enable_bonus() {
  if (size_ > 0) throw std::logic_error("EpisodeReplayBuffer::enable_bonus after a Store");
  bonus_.assign(static_cast<size_t>(capacity_) * static_cast<size_t>(num_steps_), 0.0f);
}

void EpisodeReplayBuffer::DropNewest(int k) {
  for (int i = 0; i < k && size_ > 0; ++i) {
    head_ = (head_ - 1 + capacity_) % capacity_;
    SetEnergy(head_, 0.0);
    --size_;
  }
}

void EpisodeReplayBuffer::Clear() {
  head_ = size_ = 0;
  std::fill(energy_.begin(), energy_.end(), 0.0);
  std::fill(energy_tree_.begin(), energy_tree_.end(), 0.0);
}

void EpisodeReplayBuffer::SetEnergy(int slot, double energy) {
  const double delta = energy - energy_[static_cast<size_t>(slot)];
  energy_[static_cast<size_t>(slot)] = energy;
  for (int i = slot + 1; i <= capacity_; i += i & -i) energy_tree_[static_cast<size_t>(i)] += delta;
}

double EpisodeReplayBuffer::EnergyTotal() const {
  double total = 0.0;
  for (int i = capacity_; i > 0; i -= i & -i) total += energy_tree_[static_cast<size_t>(i)];
  return total;
}

int EpisodeReplayBuffer::DrawByEnergy(double u) const {
  // Descend the Fenwick tree to the first slot whose prefix sum exceeds u.
  int pos = 0;
  int step = 1;
  while (step * 2 <= capacity_) step *= 2;
  for (; step > 0; step /= 2) {
    const int next = pos + step;
    if (next <= capacity_ && energy_tree_[static_cast<size_t>(next)] <= u) {
      pos = next;
      u -= energy_tree_[static_cast<size_t>(next)];
    }
  }
  return std::min(pos, capacity_ - 1);  // 0-based slot
}

void EpisodeReplayBuffer::Store(const Episode& e) {
  const size_t states = static_cast<size_t>(num_steps_ + 1);
  if (e.num_steps != num_steps_ || e.obs.size() != states * static_cast<size_t>(obs_dim_) ||
      e.achieved.size() != states * static_cast<size_t>(goal_dim_) ||
      e.goal.size() != static_cast<size_t>(goal_dim_) ||
      e.action.size() != static_cast<size_t>(num_steps_ * action_dim_) ||
      (!e.bonus.empty() && e.bonus.size() != static_cast<size_t>(num_steps_))) {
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
  if (has_bonus()) {
    const auto first = bonus_.begin() + static_cast<long>(s * static_cast<size_t>(num_steps_));
    if (e.bonus.empty()) {
      std::fill_n(first, num_steps_, 0.0f);
    } else {
      std::transform(e.bonus.begin(), e.bonus.end(), first,
                     [](float b) { return std::isfinite(b) ? std::clamp(b, 0.0f, 1.0f) : 0.0f; });
    }
  }
  SetEnergy(head_, TrajectoryEnergy(e.achieved.data(), num_steps_ + 1, goal_dim_, priority_.clip,
                                    priority_.dt));
  head_ = (head_ + 1) % capacity_;
  size_ = std::min(size_ + 1, capacity_);
}

int EpisodeReplayBuffer::FutureIndex(int t, int num_steps, double u) {
  return std::min(t + 1 + static_cast<int>(std::floor(u * (num_steps - t))), num_steps);
}

DrawnTransition EpisodeReplayBuffer::Draw(double future_p, std::mt19937_64& rng) const {
  // The distributions keep no state between calls (libstdc++), so building them per draw gives
  // the same stream as building them once per batch.
  std::uniform_int_distribution<int> pick_episode(0, size_ - 1);
  std::uniform_int_distribution<int> pick_t(0, num_steps_ - 1);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  DrawnTransition d;
  d.slot = -1;
  if (priority_.fraction > 0.0 && u01(rng) < priority_.fraction) {
    const double total = EnergyTotal();
    if (total > 0.0) d.slot = DrawByEnergy(u01(rng) * total);
    // No energy stored, or rounding landed on an empty or zero-energy slot: draw uniformly.
    if (d.slot >= 0 && energy_[static_cast<size_t>(d.slot)] <= 0.0) d.slot = -1;
  }
  if (d.slot < 0) d.slot = Slot(pick_episode(rng));
  d.t = pick_t(rng);
  if (u01(rng) < future_p) d.goal_state = FutureIndex(d.t, num_steps_, u01(rng));
  return d;
}

void EpisodeReplayBuffer::Sample(int batch_size, double future_p, std::mt19937_64& rng,
                                 TransitionBatch* out) const {
  if (size_ == 0) throw std::logic_error("EpisodeReplayBuffer::Sample on an empty buffer");
  const size_t n = static_cast<size_t>(batch_size), od = static_cast<size_t>(obs_dim_),
               gd = static_cast<size_t>(goal_dim_), ad = static_cast<size_t>(action_dim_);
  out->size = batch_size;
  out->obs.resize(n * od);
  out->next_obs.resize(n * od);
  out->goal.resize(n * gd);
  out->action.resize(n * ad);
  out->reward.resize(n);
  next_achieved_.resize(n * gd);  // ag_{t+1} of each row, for the reward
  const bool bonus = has_bonus() && bonus_scale_ != 0.0f;
  if (bonus) row_bonus_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const DrawnTransition d = Draw(future_p, rng);
    if (bonus) row_bonus_[i] = bonus_[static_cast<size_t>(d.slot * num_steps_ + d.t)];
    const float* obs = obs_row(d.slot, d.t);
    std::memcpy(&out->obs[i * od], obs, sizeof(float) * od);
    std::memcpy(&out->next_obs[i * od], obs + obs_dim_, sizeof(float) * od);
    std::memcpy(&out->action[i * ad], action_row(d.slot, d.t), sizeof(float) * ad);
    std::memcpy(&next_achieved_[i * gd], achieved_rows(d.slot) + (d.t + 1) * goal_dim_,
                sizeof(float) * gd);
    std::memcpy(&out->goal[i * gd], goal_of(d), sizeof(float) * gd);
  }
  reward_(next_achieved_.data(), out->goal.data(), batch_size, goal_dim_, out->reward.data());
  if (!bonus) return;
  for (size_t i = 0; i < n; ++i) {
    out->reward[i] = std::min(0.0f, out->reward[i] + bonus_scale_ * row_bonus_[i]);
  }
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
  if (has_bonus()) e.bonus = slice(bonus_, slot, static_cast<size_t>(num_steps_));
  return e;
}

}  // namespace bdrl::rl
