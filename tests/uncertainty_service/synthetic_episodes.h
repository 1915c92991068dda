// Synthetic episodes and requests for the uncertainty-service tests (seeded, deterministic).
#pragma once

#include <cmath>
#include <random>
#include <string>

#include "bdrl/episode_data_t.hpp"
#include "bdrl/uncertainty_request_t.hpp"
#include "rl/replay_buffer.h"
#include "uncertainty_service/uncertainty_server.h"

namespace bdrl::uncertainty::synthetic {

// The service at test size: a 2 x 32 trunk, T = 8, warm after 2 episodes and 5 updates.
inline UncertaintyServerConfig SmallServerConfig(int state_dim, uint64_t seed) {
  UncertaintyServerConfig c;
  c.network.state_dim = state_dim;
  c.network.hidden = {32, 32};
  c.network.return_hidden = 16;
  c.estimator.mc_samples = 8;
  c.trainer.batch_size = 32;
  c.trainer.buffer_transitions = 20000;
  c.warmup_episodes = 2;
  c.warmup_updates = 5;
  c.seed = seed;
  return c;
}

// A random-walk episode: achieved goal = first three observation values; every observation
// value is distinct so a sampled row identifies its (episode, t).
inline rl::Episode RandomEpisode(int steps, int obs_dim, int action_dim, std::mt19937_64& rng) {
  std::normal_distribution<float> step(0.0f, 0.02f);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  rl::Episode e;
  e.num_steps = steps;
  std::vector<float> o(static_cast<size_t>(obs_dim));
  for (auto& v : o) v = u(rng);
  for (int t = 0; t <= steps; ++t) {
    for (auto& v : o) v += step(rng);
    e.obs.insert(e.obs.end(), o.begin(), o.end());
    e.achieved.insert(e.achieved.end(), o.begin(), o.begin() + 3);
  }
  for (int k = 0; k < 3; ++k) e.goal.push_back(o[static_cast<size_t>(k)] + 0.1f * u(rng));
  for (int i = 0; i < steps * action_dim; ++i) e.action.push_back(u(rng));
  return e;
}

inline episode_data_t ToMessage(const rl::Episode& e, int obs_dim, int action_dim,
                                const std::string& run_id, int64_t index) {
  episode_data_t d{};
  d.run_id = run_id;
  d.episode = index;
  d.num_steps = e.num_steps;
  d.obs_dim = obs_dim;
  d.num_states = e.num_steps + 1;
  d.action_dim = action_dim;
  for (int t = 0; t <= e.num_steps; ++t) {
    d.observation.emplace_back(e.obs.begin() + t * obs_dim, e.obs.begin() + (t + 1) * obs_dim);
    d.achieved_goal.emplace_back(e.achieved.begin() + 3 * t, e.achieved.begin() + 3 * t + 3);
  }
  for (int k = 0; k < 3; ++k) d.desired_goal[k] = e.goal[static_cast<size_t>(k)];
  for (int t = 0; t < e.num_steps; ++t) {
    d.action.emplace_back(e.action.begin() + t * action_dim,
                          e.action.begin() + (t + 1) * action_dim);
  }
  d.reward.assign(static_cast<size_t>(e.num_steps), -1.0f);
  d.source.assign(static_cast<size_t>(e.num_steps), 0);
  d.u_model.assign(static_cast<size_t>(e.num_steps), 0.0f);
  d.u_aleatoric = d.u_model;
  d.u_reward = d.u_model;
  return d;
}

inline uncertainty_request_t MakeRequest(const std::string& run_id, int64_t seq, int num_envs,
                                         int state_dim, int action_dim = 4) {
  uncertainty_request_t r{};
  r.run_id = run_id;
  r.seq = seq;
  r.episode = 3;
  r.num_envs = num_envs;
  r.state_dim = state_dim;
  r.action_dim = action_dim;
  for (int e = 0; e < num_envs; ++e) {
    std::vector<float> s(static_cast<size_t>(state_dim)), a(static_cast<size_t>(action_dim));
    for (int j = 0; j < state_dim; ++j) s[static_cast<size_t>(j)] = std::sin(0.3f * j + e);
    for (int j = 0; j < action_dim; ++j) a[static_cast<size_t>(j)] = 0.2f * std::cos(j + e);
    r.state.push_back(s);
    r.prev_action.push_back(a);
    for (auto& v : a) v = -v;
    r.policy_action.push_back(a);
  }
  return r;
}

}  // namespace bdrl::uncertainty::synthetic
