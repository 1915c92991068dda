// A valid message of every bdrl type (non-empty strings and arrays, so that every length and
// count is exercised) and the hostile encodings that crashed or stalled the services before
// received bytes were validated (lcmtypes/lcm_validate.h).
#pragma once

#include <climits>
#include <cstdint>
#include <string>
#include <vector>

#include "bdrl/episode_data_t.hpp"
#include "bdrl/episode_summary_t.hpp"
#include "bdrl/evaluation_result_t.hpp"
#include "bdrl/heartbeat_t.hpp"
#include "bdrl/policy_snapshot_t.hpp"
#include "bdrl/record_ack_t.hpp"
#include "bdrl/sim_batch_command_t.hpp"
#include "bdrl/sim_batch_observation_t.hpp"
#include "bdrl/sim_command_t.hpp"
#include "bdrl/sim_observation_t.hpp"
#include "bdrl/sim_state_t.hpp"
#include "bdrl/training_stats_t.hpp"
#include "bdrl/uncertainty_reply_t.hpp"
#include "bdrl/uncertainty_request_t.hpp"
#include "bdrl/video_t.hpp"
#include "support/lcm_encode.h"

namespace bdrl::samples {

inline void PutInt32(std::vector<uint8_t>& bytes, size_t offset, int32_t value) {
  const auto raw = static_cast<uint32_t>(value);
  for (size_t i = 0; i < 4; ++i) bytes[offset + i] = static_cast<uint8_t>(raw >> (24 - 8 * i));
}

inline std::vector<std::vector<float>> Rows(int rows, int cols, float base) {
  std::vector<std::vector<float>> m(static_cast<size_t>(rows));
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c)
      m[static_cast<size_t>(r)].push_back(base + 0.01f * (r * cols + c));
  }
  return m;
}

inline uncertainty_request_t Request(const std::string& run_id, int envs, int state_dim,
                                     int action_dim) {
  uncertainty_request_t r{};
  r.utime = 1700000000000000;
  r.run_id = run_id;
  r.seq = 42;
  r.evaluation = 1;
  r.episode = 3;
  r.num_envs = envs;
  r.state_dim = state_dim;
  r.action_dim = action_dim;
  r.state = Rows(envs, state_dim, 0.5f);
  r.prev_action = Rows(envs, action_dim, -0.5f);
  r.policy_action = Rows(envs, action_dim, 0.25f);
  return r;
}

inline uncertainty_reply_t Reply() {
  uncertainty_reply_t r{};
  r.run_id = "reply-run";
  r.seq = 7;
  r.status = uncertainty_reply_t::STATUS_BAD_REQUEST;
  r.error = "state_dim 12";
  r.num_envs = 2;
  r.action_dim = 4;
  r.action = Rows(2, 4, 0.1f);
  r.source = {0, 1};
  r.u_model = {0.1f, 0.2f};
  r.u_aleatoric = {0.3f, 0.4f};
  r.u_reward = {0.5f, 0.6f};
  r.acceptance_rate = {0.7f, 0.8f};
  r.mean_action = Rows(2, 4, -0.2f);
  r.mean_advantage = {1.5f, -0.5f};
  return r;
}

inline episode_data_t EpisodeData(int steps, int obs_dim, int action_dim) {
  episode_data_t d{};
  d.run_id = "data-run";
  d.episode = 9;
  d.env_id = 1;
  d.num_steps = steps;
  d.obs_dim = obs_dim;
  d.num_states = steps + 1;
  d.action_dim = action_dim;
  d.observation = Rows(steps + 1, obs_dim, 1.0f);
  d.achieved_goal = Rows(steps + 1, 3, 2.0f);
  d.desired_goal[0] = 0.1f;
  d.action = Rows(steps, action_dim, 3.0f);
  d.reward.assign(static_cast<size_t>(steps), -1.0f);
  d.source.assign(static_cast<size_t>(steps), 1);
  d.u_model.assign(static_cast<size_t>(steps), 0.1f);
  d.u_aleatoric.assign(static_cast<size_t>(steps), 0.2f);
  d.u_reward.assign(static_cast<size_t>(steps), 0.3f);
  return d;
}

inline episode_summary_t Summary() {
  episode_summary_t e{};
  e.run_id = "summary-run";
  e.task = "FetchPush";
  e.algorithm = "sac";
  e.episode = 12;
  e.length = 50;
  e.episode_return = -20.0;
  return e;
}

inline evaluation_result_t Evaluation() {
  evaluation_result_t e{};
  e.run_id = "eval-run";
  e.num_episodes = 10;
  e.success_rate = 0.5;
  return e;
}

inline heartbeat_t Heartbeat() {
  heartbeat_t b{};
  b.run_id = "beat-run";
  b.service = "bdrl-uncertainty";
  b.instance = "main";
  b.pid = 1234;
  b.state = heartbeat_t::STATE_OK;
  b.message = "serving";
  b.period_s = 1.0;
  for (const char* name : {"requests", "decode_error", "x"}) {
    b.counter_names.emplace_back(name);
    b.counter_values.push_back(static_cast<int64_t>(b.counter_values.size()) * 10);
  }
  b.num_counters = 3;
  return b;
}

inline sim_command_t Command(int32_t env_id, int action_dim) {
  sim_command_t c{};
  c.run_id = "cmd-run";
  c.seq = 100 + env_id;
  c.env_id = env_id;
  c.command = sim_command_t::COMMAND_STEP;
  c.action_dim = action_dim;
  for (int i = 0; i < action_dim; ++i) c.action.push_back(0.1 * i);
  c.u_model = 0.5f;
  return c;
}

inline sim_batch_command_t BatchCommand(int count) {
  sim_batch_command_t b{};
  b.run_id = "cmd-run";
  b.num_commands = count;
  for (int i = 0; i < count; ++i) b.commands.push_back(Command(i, 4));
  return b;
}

inline sim_observation_t Observation(int32_t env_id, int obs_dim) {
  sim_observation_t o{};
  o.run_id = "obs-run";
  o.seq = 5;
  o.env_id = env_id;
  o.status = sim_observation_t::STATUS_OK;
  o.error = "";
  o.task = "FetchReach";
  o.step = 3;
  o.obs_dim = obs_dim;
  for (int i = 0; i < obs_dim; ++i) o.observation.push_back(0.01 * i);
  o.achieved_goal[1] = 0.2;
  o.success = 1;
  return o;
}

inline sim_batch_observation_t BatchObservation(int count) {
  sim_batch_observation_t b{};
  b.run_id = "obs-run";
  b.num_observations = count;
  for (int i = 0; i < count; ++i) b.observations.push_back(Observation(i, 10));
  b.observations[0].error = "bad action";
  return b;
}

inline sim_state_t State() {
  sim_state_t s{};
  s.run_id = "state-run";
  s.task = "FetchPush";
  s.step = 4;
  s.nq = 15;
  for (int i = 0; i < 15; ++i) s.qpos.push_back(0.1 * i);
  return s;
}

inline training_stats_t Training() {
  training_stats_t t{};
  t.run_id = "train-run";
  t.source = "agent";
  t.algorithm = "sac";
  t.updates = 1000;
  return t;
}

inline record_ack_t RecordAck() {
  record_ack_t a{};
  a.run_id = "ack-run";
  a.timeline = 1700000000000000;
  a.next_record = 42;
  a.records = 42;
  return a;
}

// SAC-shaped: an actor [in, hidden, 2k] and twin critics [in + k, hidden, 1].
inline policy_snapshot_t PolicySnapshot(int obs_dim, int goal_dim, int action_dim, int hidden) {
  policy_snapshot_t s{};
  s.utime = 7;
  s.run_id = "snapshot-run";
  s.episode = 50;
  s.counter = 2500;
  s.algorithm = "sac";
  s.gamma = 0.98f;
  const int in = obs_dim + goal_dim;
  s.actor_sizes = {in, hidden, hidden, hidden, 2 * action_dim};
  s.critic_sizes = {in + action_dim, hidden, hidden, hidden, 1};
  s.num_actor_sizes = static_cast<int32_t>(s.actor_sizes.size());
  s.num_critic_sizes = static_cast<int32_t>(s.critic_sizes.size());
  s.num_critics = 2;
  s.obs_dim = obs_dim;
  s.obs_mean.assign(static_cast<size_t>(obs_dim), 0.5);
  s.obs_std.assign(static_cast<size_t>(obs_dim), 2.0);
  s.goal_dim = goal_dim;
  s.goal_mean.assign(static_cast<size_t>(goal_dim), -0.5);
  s.goal_std.assign(static_cast<size_t>(goal_dim), 1.0);
  int64_t n = 0;
  for (const auto* sizes : {&s.actor_sizes, &s.critic_sizes, &s.critic_sizes}) {
    for (size_t l = 0; l + 1 < sizes->size(); ++l) {
      n += int64_t{(*sizes)[l]} * (*sizes)[l + 1] + (*sizes)[l + 1];
    }
  }
  s.num_params = static_cast<int32_t>(n);
  s.params.assign(static_cast<size_t>(n), 0.01f);
  return s;
}

inline video_t Video() {
  video_t v{};
  v.run_id = "video-run";
  v.path = "/tmp/x.mp4";
  v.num_frames = 51;
  return v;
}

// 88 bytes whose first string length (run_id, at byte 16) is INT32_MIN: lcm-gen's decoder
// computes length - 1 (signed overflow) and copies 2 GiB out of the 88-byte buffer.
inline std::vector<uint8_t> HostileRequestStringLength() {
  std::vector<uint8_t> bytes = testing::Encode(Request("run-0123456789", 1, 4, 1));
  PutInt32(bytes, 16, INT32_MIN);
  return bytes;
}

// 80 bytes with num_envs = 2^28 and empty rows: the arrays take no bytes, so only the maximum
// rejects it; lcm-gen's decoder resizes three vectors to 2^28 rows (gigabytes) first.
inline std::vector<uint8_t> HostileRequestNumEnvs() {
  const std::string run_id(30, 'r');
  std::vector<uint8_t> bytes = testing::Encode(Request(run_id, 0, 0, 0));
  PutInt32(bytes, 8 + 8 + 4 + run_id.size() + 1 + 8 + 1 + 8, 1 << 28);
  return bytes;
}

// episode_data_t with num_states = 2^28 and obs_dim = 0: the same allocation from a count.
inline std::vector<uint8_t> HostileEpisodeNumStates() {
  episode_data_t d = EpisodeData(0, 0, 0);
  d.num_states = 0;
  d.observation.clear();
  d.achieved_goal.clear();
  std::vector<uint8_t> bytes = testing::Encode(d);
  // utime, run_id, episode, env_id, num_steps, obs_dim, then num_states.
  PutInt32(bytes, 8 + 8 + 4 + d.run_id.size() + 1 + 8 + 4 + 4 + 4, 1 << 28);
  return bytes;
}

}  // namespace bdrl::samples
