// Messages for the logger and dashboard tests, and their encoding.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bdrl/episode_summary_t.hpp"
#include "bdrl/evaluation_result_t.hpp"
#include "bdrl/heartbeat_t.hpp"
#include "bdrl/training_stats_t.hpp"
#include "bdrl/video_t.hpp"
#include "support/lcm_encode.h"

namespace bdrl::logger::testing {

using bdrl::testing::Encode;

inline heartbeat_t Beat(const std::string& service, const std::string& instance,
                        const std::string& run_id, int64_t seq,
                        std::vector<std::pair<std::string, int64_t>> counters = {}) {
  heartbeat_t beat;
  beat.utime = 1700000000000000 + seq * 1000000;
  beat.run_id = run_id;
  beat.service = service;
  beat.instance = instance;
  beat.pid = 100;
  beat.seq = seq;
  beat.state = heartbeat_t::STATE_OK;
  beat.message = "serving";
  beat.period_s = 1.0;
  beat.uptime_s = static_cast<double>(seq);
  beat.rate_hz = 400.0;
  for (const auto& [name, value] : counters) {
    beat.counter_names.push_back(name);
    beat.counter_values.push_back(value);
  }
  beat.num_counters = static_cast<int32_t>(beat.counter_names.size());
  return beat;
}

// Training episode `index` of `run_id`: return -50 + index (capped at 0), success every
// `success_every`-th episode.
inline episode_summary_t Episode(const std::string& run_id, int64_t index, int success_every = 2) {
  episode_summary_t e{};
  e.utime = 1700000000000000 + index * 100000;
  e.run_id = run_id;
  e.task = "FetchPush";
  e.algorithm = "sac";
  e.bayes = true;
  e.seed = 7;
  e.episode = index;
  e.env_id = static_cast<int32_t>(index % 4);
  e.evaluation = false;
  e.episode_return = index < 50 ? -50.0 + static_cast<double>(index) : 0.0;
  e.success = index % success_every == 0;
  e.length = 50;
  e.env_steps = 50 * (index + 1);
  e.wall_time_s = 0.5 * static_cast<double>(index + 1);
  e.mean_u_model = 0.01 * static_cast<double>(index);
  e.mean_u_aleatoric = 0.2;
  e.mean_u_reward = 1.0 / static_cast<double>(index + 1);
  e.bayes_action_fraction = 0.25;
  return e;
}

inline training_stats_t Training(const std::string& run_id, const std::string& source,
                                 int64_t episode) {
  training_stats_t s;
  s.utime = 1700000000000000 + episode;
  s.run_id = run_id;
  s.source = source;
  s.algorithm = source == "agent" ? "sac" : "bayes";
  s.episode = episode;
  s.env_steps = 50 * episode;
  s.actor_loss = -1.5;
  s.critic_loss = 0.25;
  s.env_steps_per_s = source == "agent" ? 321.0 : 0.0;
  s.bayes_action_loss = source == "agent" ? 0.0 : 0.75;
  return s;
}

inline evaluation_result_t Evaluation(const std::string& run_id, int64_t episode) {
  evaluation_result_t r{};
  r.utime = 1700000000000000 + episode;
  r.run_id = run_id;
  r.episode = episode;
  r.env_steps = 50 * episode;
  r.num_episodes = 10;
  r.success_rate = 0.6;
  r.mean_return = -20.0;
  r.std_return = 3.0;
  return r;
}

inline video_t Video(const std::string& run_id, int64_t episode, const std::string& path) {
  video_t v;
  v.utime = 1700000000000000 + episode;
  v.run_id = run_id;
  v.episode = episode;
  v.path = path;
  v.num_frames = 51;
  v.width = 480;
  v.height = 480;
  v.fps = 25;
  return v;
}

}  // namespace bdrl::logger::testing
