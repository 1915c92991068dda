// VectorEnv: N goal-conditioned envs stepped in lockstep, the trainer's view of the world.
// Implemented over LCM (bdrl-sim through SimClient), in-process on FetchEnv, and by the tiny
// point-mass task of the algorithm tests. No LCM here.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "rl/replay_buffer.h"

namespace bdrl::agent {

// Thrown by Step when envs lost their episodes mid-way (a restarted bdrl-sim holds none and
// answers "send RESET first"). The trainer discards the batch's partial episodes and runs the
// batch again from its reset.
class EpisodesLostError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct VectorEnvSpec {
  std::string task;  // "FetchPush", "PointMass", ...
  int num_envs = 1;
  int obs_dim = 0;
  int goal_dim = 3;
  int action_dim = 4;
  int max_steps = 50;  // episodes are truncated here, never terminated
};

class VectorEnv {
 public:
  virtual ~VectorEnv() = default;
  virtual const VectorEnvSpec& spec() const = 0;
  // Resets every env, env i with seeds[i]; `record` asks the sim to stream the states.
  // grasped: empty, or one flag per env for the grasped start (FetchEnv::Reset); an env that
  // cannot start so throws.
  virtual void Reset(const std::vector<int64_t>& seeds, bool record, int64_t episode,
                     const std::vector<uint8_t>& grasped) = 0;
  // Steps every env; actions holds num_envs rows of action_dim values in [-1, 1]. Throws
  // EpisodesLostError when an env no longer holds its episode.
  virtual void Step(const double* actions) = 0;
  // Uncertainties of the actions of the next Step (num_envs rows of U_model, U_aleatoric,
  // U_reward), for the video strip; envs that cannot carry them ignore them.
  virtual void SetStepUncertainty(const float* /*uncertainty*/) {}
  // Origin of each env's action of the next Step (num_envs rl::kSource* values), for the video.
  virtual void SetStepSource(const int8_t* /*source*/) {}
  // Labels of the episodes of the following Resets, for the videos: evaluation 0 is training,
  // k >= 1 the run's k-th evaluation, whose env i runs its episode eval_episode + i.
  virtual void SetRecordLabel(int32_t /*evaluation*/, int32_t /*eval_episode*/,
                              const std::string& /*algorithm*/, bool /*bayes*/) {}
  // State after the last Reset or Step.
  virtual const double* observation(int env) const = 0;    // obs_dim values
  virtual const double* achieved_goal(int env) const = 0;  // goal_dim values
  virtual const double* desired_goal(int env) const = 0;   // goal_dim values
  virtual double reward(int env) const = 0;                // reward of the last step
  virtual bool success(int env) const = 0;
  // The task's reward on batches, for hindsight relabelling.
  virtual rl::RewardFunction reward_function() const { return rl::FetchSparseReward; }
};

}  // namespace bdrl::agent
