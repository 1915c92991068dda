// In-process training loops for the algorithm tests (the real trainer is agent_service/trainer).
//
// Off-policy (as baselines' HER): one episode per env with Act(explore), episodes stored in an
// EpisodeReplayBuffer, normalisers updated from HER-relabelled inputs of each new episode
// before training on it (so the first batches are not normalised by stale statistics), then
// num_envs * T * updates_per_step updates on batches relabelled with future_p (UTD 1 by default).
// Evaluation runs the deterministic policy. On-policy: rollouts of one episode per env (T =
// max_steps), bootstrapped with V(s_T).
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <random>
#include <vector>

#include "agent_service/algorithms/algorithm.h"
#include "agent_service/vector_env.h"
#include "rl/normalizer.h"
#include "rl/replay_buffer.h"

namespace bdrl::agent::testing {

inline double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// [norm(o), norm(g)] rows for an algorithm, from raw observation and goal rows.
class InputNormalizer {
 public:
  InputNormalizer(int obs_dim, int goal_dim) : obs_(obs_dim), goal_(goal_dim) {}
  int input_dim() const { return obs_.dim() + goal_.dim(); }
  void Update(const float* obs, const float* goal, int n) {
    obs_.Update(obs, n);
    goal_.Update(goal, n);
    obs_.Recompute();
    goal_.Recompute();
  }
  void Normalize(const float* obs, const float* goal, int n, float* out) {
    scratch_obs_.resize(static_cast<size_t>(n * obs_.dim()));
    scratch_goal_.resize(static_cast<size_t>(n * goal_.dim()));
    obs_.Normalize(obs, n, scratch_obs_.data());
    goal_.Normalize(goal, n, scratch_goal_.data());
    for (int i = 0; i < n; ++i) {
      std::copy_n(&scratch_obs_[static_cast<size_t>(i * obs_.dim())], obs_.dim(),
                  out + i * input_dim());
      std::copy_n(&scratch_goal_[static_cast<size_t>(i * goal_.dim())], goal_.dim(),
                  out + i * input_dim() + obs_.dim());
    }
  }

 private:
  rl::ObservationNormalizer obs_, goal_;
  std::vector<float> scratch_obs_, scratch_goal_;
};

// Raw observation and goal rows of every env.
inline void ReadState(const VectorEnv& env, std::vector<float>* obs, std::vector<float>* goal,
                      std::vector<float>* achieved) {
  const VectorEnvSpec& s = env.spec();
  obs->resize(static_cast<size_t>(s.num_envs * s.obs_dim));
  goal->resize(static_cast<size_t>(s.num_envs * s.goal_dim));
  achieved->resize(static_cast<size_t>(s.num_envs * s.goal_dim));
  for (int i = 0; i < s.num_envs; ++i) {
    std::copy_n(env.observation(i), s.obs_dim, obs->begin() + i * s.obs_dim);
    std::copy_n(env.desired_goal(i), s.goal_dim, goal->begin() + i * s.goal_dim);
    std::copy_n(env.achieved_goal(i), s.goal_dim, achieved->begin() + i * s.goal_dim);
  }
}

inline std::vector<int64_t> Seeds(int n, int64_t first) {
  std::vector<int64_t> seeds;
  for (int i = 0; i < n; ++i) seeds.push_back(first + i);
  return seeds;
}

// Episode outcome: success rate (final step) and mean return.
// Sums over episodes inside the loops; means once Evaluate returns them.
struct EvalResult {
  double success = 0.0;
  double mean_return = 0.0;
};

struct OffPolicyLoopConfig {
  int batch_size = 128;
  double future_p = 0.8;     // HER relabel probability (k = 4)
  int updates_per_step = 1;  // UTD
  uint64_t seed = 1;
};

class OffPolicyLoop {
 public:
  OffPolicyLoop(VectorEnv& env, OffPolicyAlgorithm& algo, OffPolicyLoopConfig config)
      : env_(env),
        algo_(algo),
        config_(config),
        spec_(env.spec()),
        buffer_(1000000, spec_.max_steps, spec_.obs_dim, spec_.goal_dim, spec_.action_dim,
                env.reward_function()),
        norm_(spec_.obs_dim, spec_.goal_dim),
        rng_(config.seed) {}

  // One episode per env with exploration, then the updates for those steps.
  void TrainEpisodes() {
    const int n = spec_.num_envs, T = spec_.max_steps;
    std::vector<rl::Episode> episodes(static_cast<size_t>(n));
    Rollout(Seeds(n, static_cast<int64_t>(config_.seed) * 1000000 + episodes_), true, &episodes,
            nullptr);
    episodes_ += n;
    std::vector<float> obs, goal;
    for (const rl::Episode& e : episodes) {
      buffer_.Store(e);
      buffer_.RelabelledInputs(e, config_.future_p, rng_, &obs, &goal);
      norm_.Update(obs.data(), goal.data(), T);
    }
    for (int u = 0; u < n * T * config_.updates_per_step; ++u) TrainStep();
  }

  // Deterministic policy on `episodes` (rounded up to a multiple of num_envs), seeds 10^9 + first.
  EvalResult Evaluate(int episodes, int64_t first_seed) {
    const int n = spec_.num_envs;
    EvalResult result;
    int done = 0;
    for (; done < episodes; done += n) {
      Rollout(Seeds(n, 1000000000 + first_seed + done), false, nullptr, &result);
    }
    result.success /= done;
    result.mean_return /= done;
    return result;
  }

  // Every action taken so far while training (for determinism tests).
  const std::vector<float>& actions_taken() const { return actions_taken_; }
  int64_t env_steps() const { return static_cast<int64_t>(episodes_) * spec_.max_steps; }

 private:
  void Rollout(const std::vector<int64_t>& seeds, bool explore, std::vector<rl::Episode>* episodes,
               EvalResult* result) {
    const int n = spec_.num_envs, T = spec_.max_steps, k = spec_.action_dim;
    env_.Reset(seeds, false, 0, {});
    std::vector<float> obs, goal, achieved, inputs(static_cast<size_t>(n * norm_.input_dim()));
    std::vector<float> actions(static_cast<size_t>(n * k));
    std::vector<double> env_actions(actions.size());
    std::vector<double> returns(static_cast<size_t>(n), 0.0);
    for (int t = 0; t <= T; ++t) {
      ReadState(env_, &obs, &goal, &achieved);
      if (episodes != nullptr) {
        for (int i = 0; i < n; ++i) {
          rl::Episode& e = (*episodes)[static_cast<size_t>(i)];
          e.num_steps = T;
          e.obs.insert(e.obs.end(), &obs[static_cast<size_t>(i * spec_.obs_dim)],
                       &obs[static_cast<size_t>((i + 1) * spec_.obs_dim)]);
          e.achieved.insert(e.achieved.end(), &achieved[static_cast<size_t>(i * spec_.goal_dim)],
                            &achieved[static_cast<size_t>((i + 1) * spec_.goal_dim)]);
          if (t == 0) {
            e.goal.assign(&goal[static_cast<size_t>(i * spec_.goal_dim)],
                          &goal[static_cast<size_t>((i + 1) * spec_.goal_dim)]);
          }
        }
      }
      if (t == T) break;
      norm_.Normalize(obs.data(), goal.data(), n, inputs.data());
      algo_.Act(inputs.data(), n, explore, actions.data());
      if (explore) actions_taken_.insert(actions_taken_.end(), actions.begin(), actions.end());
      if (episodes != nullptr) {
        for (int i = 0; i < n; ++i) {
          rl::Episode& e = (*episodes)[static_cast<size_t>(i)];
          e.action.insert(e.action.end(), &actions[static_cast<size_t>(i * k)],
                          &actions[static_cast<size_t>((i + 1) * k)]);
        }
      }
      std::copy(actions.begin(), actions.end(), env_actions.begin());
      env_.Step(env_actions.data());
      for (int i = 0; i < n; ++i) returns[static_cast<size_t>(i)] += env_.reward(i);
    }
    if (result != nullptr) {
      for (int i = 0; i < n; ++i) {
        result->success += env_.success(i) ? 1.0 : 0.0;  // sums; Evaluate divides
        result->mean_return += returns[static_cast<size_t>(i)];
      }
    }
  }

  void TrainStep() {
    buffer_.Sample(config_.batch_size, config_.future_p, rng_, &batch_);
    const size_t rows = static_cast<size_t>(batch_.size * norm_.input_dim());
    inputs_.resize(rows);
    next_inputs_.resize(rows);
    norm_.Normalize(batch_.obs.data(), batch_.goal.data(), batch_.size, inputs_.data());
    norm_.Normalize(batch_.next_obs.data(), batch_.goal.data(), batch_.size, next_inputs_.data());
    algo_.Update({batch_.size, inputs_.data(), next_inputs_.data(), batch_.action.data(),
                  batch_.reward.data()});
  }

  VectorEnv& env_;
  OffPolicyAlgorithm& algo_;
  OffPolicyLoopConfig config_;
  VectorEnvSpec spec_;
  rl::EpisodeReplayBuffer buffer_;
  InputNormalizer norm_;
  std::mt19937_64 rng_;
  int episodes_ = 0;
  rl::TransitionBatch batch_;
  std::vector<float> inputs_, next_inputs_, actions_taken_;
};

// PPO: rollouts of one episode per env (T = max_steps), so the only truncation is the rollout's
// end, bootstrapped with V(s_T) (a time limit, not a terminal state). The env executes clip(a, -1,
// 1); the rollout keeps the unclipped sample whose log-prob Act returned. Normalisers follow the
// visited states.
class OnPolicyLoop {
 public:
  OnPolicyLoop(VectorEnv& env, OnPolicyAlgorithm& algo)
      : env_(env), algo_(algo), spec_(env.spec()), norm_(spec_.obs_dim, spec_.goal_dim) {
    const int n = spec_.num_envs, T = spec_.max_steps;
    rollout_.num_steps = T;
    rollout_.num_envs = n;
    rollout_.inputs.resize(static_cast<size_t>(T * n * norm_.input_dim()));
    rollout_.actions.resize(static_cast<size_t>(T * n * spec_.action_dim));
    rollout_.log_probs.resize(static_cast<size_t>(T * n));
    rollout_.values.resize(static_cast<size_t>(T * n));
    rollout_.rewards.resize(static_cast<size_t>(T * n));
    rollout_.last_values.resize(static_cast<size_t>(n));
  }

  void TrainRollout(int64_t first_seed) {
    Run(Seeds(spec_.num_envs, first_seed), true, nullptr);
    algo_.Update(rollout_);
  }

  EvalResult Evaluate(int episodes, int64_t first_seed) {
    const int n = spec_.num_envs;
    EvalResult result;
    int done = 0;
    for (; done < episodes; done += n)
      Run(Seeds(n, 1000000000 + first_seed + done), false, &result);
    result.success /= done;
    result.mean_return /= done;
    return result;
  }

 private:
  // explore: fills rollout_ and updates the normalisers afterwards; else evaluates into result.
  void Run(const std::vector<int64_t>& seeds, bool explore, EvalResult* result) {
    const int n = spec_.num_envs, T = spec_.max_steps, k = spec_.action_dim;
    const int in = norm_.input_dim();
    env_.Reset(seeds, false, 0, {});
    std::vector<float> obs, goal, achieved, visited_obs, visited_goal;
    std::vector<float> inputs(static_cast<size_t>(n * in)), actions(static_cast<size_t>(n * k));
    std::vector<float> log_probs(static_cast<size_t>(n)), values(static_cast<size_t>(n));
    std::vector<double> env_actions(actions.size());
    std::vector<double> returns(static_cast<size_t>(n), 0.0);
    for (int t = 0; t <= T; ++t) {
      ReadState(env_, &obs, &goal, &achieved);
      visited_obs.insert(visited_obs.end(), obs.begin(), obs.end());
      visited_goal.insert(visited_goal.end(), goal.begin(), goal.end());
      norm_.Normalize(obs.data(), goal.data(), n, inputs.data());
      if (t == T) {  // V(s_T) for the truncation bootstrap
        algo_.Act(inputs.data(), n, false, actions.data(), log_probs.data(),
                  rollout_.last_values.data());
        break;
      }
      const auto row = static_cast<size_t>(t * n);
      algo_.Act(inputs.data(), n, explore, actions.data(), log_probs.data(), values.data());
      if (explore) {
        std::copy(inputs.begin(), inputs.end(), &rollout_.inputs[row * static_cast<size_t>(in)]);
        std::copy(actions.begin(), actions.end(), &rollout_.actions[row * static_cast<size_t>(k)]);
        std::copy(log_probs.begin(), log_probs.end(), &rollout_.log_probs[row]);
        std::copy(values.begin(), values.end(), &rollout_.values[row]);
      }
      for (size_t j = 0; j < actions.size(); ++j) {
        env_actions[j] = std::clamp(static_cast<double>(actions[j]), -1.0, 1.0);
      }
      env_.Step(env_actions.data());
      for (int i = 0; i < n; ++i) {
        returns[static_cast<size_t>(i)] += env_.reward(i);
        rollout_.rewards[row + static_cast<size_t>(i)] = static_cast<float>(env_.reward(i));
      }
    }
    if (explore) norm_.Update(visited_obs.data(), visited_goal.data(), (T + 1) * n);
    if (result != nullptr) {
      for (int i = 0; i < n; ++i) {
        result->success += env_.success(i) ? 1.0 : 0.0;  // sums; Evaluate divides
        result->mean_return += returns[static_cast<size_t>(i)];
      }
    }
  }

  VectorEnv& env_;
  OnPolicyAlgorithm& algo_;
  VectorEnvSpec spec_;
  InputNormalizer norm_;
  Rollout rollout_;
};

}  // namespace bdrl::agent::testing
