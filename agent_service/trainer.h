// Trainer: the agent's loop without LCM. Drives a VectorEnv in lockstep with batched inference
// across envs, stores whole episodes with HER, keeps separate observation and goal normalisers
// (updated from relabelled samples before training on an episode), trains an off-policy
// algorithm at a configurable update-to-data ratio or PPO on each rollout, evaluates
// deterministically, and checkpoints. Results go to a TrainerObserver as the LCM types
// (plain structs; nothing here touches LCM).
#pragma once

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "agent_service/algorithm.h"
#include "agent_service/vector_env.h"
#include "bdrl/episode_data_t.hpp"
#include "bdrl/episode_summary_t.hpp"
#include "bdrl/evaluation_result_t.hpp"
#include "bdrl/training_stats_t.hpp"
#include "rl/action_selector.h"
#include "rl/normalizer.h"
#include "rl/replay_buffer.h"

namespace bdrl::agent {

struct TrainerConfig {
  std::string run_id;                  // names every message and file of the run
  std::string algorithm = "sac";       // ddpg, td3, sac, ppo (labels messages)
  bool bayes = false;                  // labels messages; the selector arrives with issue 4
  int64_t seed = 1;                    // fixes env sampling, network init and exploration
  int episodes = 300;                  // training episodes in total (all envs together)
  bool her = true;                     // hindsight relabelling (off-policy only)
  int her_k = 4;                       // future_p = 1 - 1/(1+k) = 0.8
  rl::EnergyPriority energy_priority;  // EBP episode prioritisation (fraction 0: uniform replay)
  int batch_size = 256;                // minibatch of each update
  int64_t buffer_size = 1000000;       // replay capacity in transitions
  double updates_per_step = 1.0;       // update-to-data ratio: updates per env step collected
  int random_episodes = 0;             // first episodes act uniformly at random (all envs together)
  // Probability that a training episode starts with the object held in the closed gripper
  // (HER paper Sec. 4.1: "start half of the training episodes from this state"); 0: never.
  // Evaluation episodes always start as the task does.
  double grasp_start = 0.0;
  // Critic check of the Bayesian selector's choice (DDPG, TD3, SAC): where it picks the Bayesian
  // network's action a_hat, a_hat is executed only if the agent's critic rates it at least as
  // high as the policy's a_pi, Q(s, a_hat) >= Q(s, a_pi); else a_pi. "off", "eval" (evaluation
  // episodes only) or "all" (training too).
  std::string critic_gate = "off";
  int learning_starts = 1;   // episodes in the buffer before the first update
  int eval_every = 0;        // evaluate every N training episodes (0: never)
  int eval_episodes = 10;    // deterministic episodes per evaluation
  int record_every = 0;      // record every Nth training episode batch for video (0: none)
  bool record_eval = false;  // record every evaluation episode for video
  int stats_every = 1;       // publish training stats every N episode batches
  bool eval_data = false;    // also hand evaluation episodes' data to the observer
                             // (diagnostics only: the uncertainty service never sees it)
};

// Receives what the agent publishes; the LCM shell forwards it, tests record it.
class TrainerObserver {
 public:
  virtual ~TrainerObserver() = default;
  virtual void OnEpisode(const episode_summary_t& summary, const episode_data_t* data) = 0;
  virtual void OnTrainStats(const training_stats_t& stats) = 0;
  virtual void OnEvaluation(const evaluation_result_t& result) = 0;
};

class Trainer {
 public:
  // Exactly one of off_policy / on_policy is non-null.
  Trainer(TrainerConfig config, VectorEnv& env, std::unique_ptr<OffPolicyAlgorithm> off_policy,
          std::unique_ptr<OnPolicyAlgorithm> on_policy, TrainerObserver* observer);
  ~Trainer();

  // Runs training episode batches until `episodes` are done (or `max_batches` more, if >= 0).
  void Train(int max_batches = -1);
  // Runs n deterministic episodes; publishes and returns the result.
  evaluation_result_t Evaluate(int n);

  // Stores an episode not collected by the policy (e.g. a scripted demonstration) in the replay
  // and updates the normalisers as for a collected one; no update, no message, no counters.
  void AddDemonstration(const rl::Episode& episode);
  // HER's relabelling probability, 1 - 1/(1 + k); 0 with HER off.
  double future_p() const { return config_.her ? 1.0 - 1.0 / (1.0 + config_.her_k) : 0.0; }

  // Checkpoint: network and optimiser tensors, normalisers, counters, the random streams (the
  // trainer's and the algorithm's), the returns so far and the replay buffer, all exact, so a
  // run resumed at an episode boundary continues bit for bit as if it had not stopped (with
  // the Bayesian selector off: bdrl-uncertainty keeps its own state). Written atomically.
  void SaveCheckpoint(const std::string& path);
  // Throws std::runtime_error naming the file, also on a file of an older format.
  void LoadCheckpoint(const std::string& path);

  int64_t episodes_done() const { return episodes_done_; }
  int64_t env_steps() const { return env_steps_; }
  // Returns and final-step successes of the standard-start training episodes, in order; the
  // grasped starts (grasp_start) are only counted, since theirs are not task returns.
  const std::vector<double>& returns() const { return returns_; }
  const std::vector<char>& successes() const { return successes_; }
  // Only standard starts keep a return, so the grasped ones are the episodes without one.
  int64_t grasped_episodes() const {
    return episodes_done_ - static_cast<int64_t>(returns_.size());
  }
  // Bayesian choices the critic check (critic_gate) replaced by the policy's action.
  int64_t gated_steps() const { return gated_steps_; }
  // Whether training episode `episode` of this run starts grasped: a hash of (seed, episode)
  // against grasp_start, so it never draws from the trainer's random stream.
  bool StartsGrasped(int64_t episode) const;
  double elapsed_s() const;
  const TrainerConfig& config() const { return config_; }
  int input_dim() const { return spec_.obs_dim + spec_.goal_dim; }
  // Routes every non-random action through `selector` (the Bayesian mechanism); null: off.
  void set_action_selector(rl::ActionSelector* selector) { selector_ = selector; }

 private:
  struct Batch;  // one lockstep episode per env
  void RunEpisodes(bool evaluation, Batch* batch);
  void Select(bool evaluation, int t, Batch* batch, std::vector<float>* actions,
              std::vector<float>* prev_action);
  void NormalizeInputs(const float* obs, const float* goal, int n, float* inputs) const;
  void StoreAndTrain(const Batch& batch);
  void StoreEpisode(const rl::Episode& episode);  // replay + normaliser sums (no Recompute)
  void TrainPpo(const Batch& batch);
  void Publish(const Batch& batch, bool evaluation);
  void PublishStats();

  TrainerConfig config_;
  VectorEnv& env_;
  VectorEnvSpec spec_;
  std::unique_ptr<OffPolicyAlgorithm> off_policy_;
  std::unique_ptr<OnPolicyAlgorithm> on_policy_;
  TrainerObserver* observer_;
  rl::ActionSelector* selector_ = nullptr;
  rl::Selection selection_;
  std::vector<float> proposal_, step_uncertainty_;          // Select() scratch, n x 4 and n x 3
  std::vector<float> gate_inputs_, gate_actions_, gate_q_;  // GateByCritic() scratch, 2n rows
  int64_t gated_steps_ = 0;                      // Bayesian choices the critic check overruled
  bool gate_train_ = false, gate_eval_ = false;  // critic_gate, parsed once (Select runs per step)
  // Replaces selection_'s Bayesian actions that the critic rates below a_pi (critic_gate).
  void GateByCritic(const float* policy_action, int n);
  rl::EpisodeReplayBuffer buffer_;
  rl::ObservationNormalizer obs_norm_, goal_norm_;
  std::mt19937_64 rng_;
  std::unique_ptr<Batch> batch_;
  rl::TransitionBatch sample_;
  std::vector<float> inputs_, next_inputs_, scratch_obs_, scratch_goal_;
  int64_t episodes_done_ = 0, env_steps_ = 0, batches_ = 0, updates_ = 0;
  double start_s_ = 0.0, update_seconds_ = 0.0, env_seconds_ = 0.0;
  std::vector<double> returns_;
  std::vector<char> successes_;
};

}  // namespace bdrl::agent
