// Trainer: the agent's rollout loop without LCM. Drives a VectorEnv in lockstep with batched
// inference across envs, normalises inputs with separate observation and goal normalisers,
// routes actions through the Bayesian selector (bayes_routing.h), evaluates deterministically,
// publishes every episode and checkpoints. What differs between off-policy training (HER replay,
// update-to-data ratio) and PPO (on-policy rollouts) is its Learner (learner.h). Results go to a
// TrainerObserver as the LCM types (plain structs; nothing here touches LCM).
#pragma once

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "agent_service/algorithms/algorithm.h"
#include "agent_service/bayes_routing.h"
#include "agent_service/episode_batch.h"
#include "agent_service/learner.h"
#include "agent_service/vector_env.h"
#include "bdrl/episode_data_t.hpp"
#include "bdrl/episode_summary_t.hpp"
#include "bdrl/evaluation_result_t.hpp"
#include "bdrl/policy_snapshot_t.hpp"
#include "bdrl/training_stats_t.hpp"
#include "rl/action_selector.h"
#include "rl/normalizer.h"
#include "rl/replay_buffer.h"

namespace bdrl::agent {

struct TrainerConfig {
  std::string run_id;                  // names every message and file of the run
  std::string algorithm = "sac";       // ddpg, td3, sac, ppo (labels messages)
  bool bayes = false;                  // labels messages; set_action_selector routes the actions
  int64_t seed = 1;                    // fixes env sampling, network init and exploration
  int episodes = 300;                  // training episodes in total (all envs together)
  bool her = true;                     // hindsight relabelling (off-policy only)
  int her_k = 4;                       // future_p = 1 - 1/(1+k) = 0.8
  rl::EnergyPriority energy_priority;  // EBP episode prioritisation (fraction 0: uniform replay)
  int batch_size = 256;                // minibatch of each update
  int64_t buffer_size = 1000000;       // replay capacity in transitions
  double updates_per_step = 1.0;       // update-to-data ratio: updates per env step collected
  int random_episodes = 0;             // first episodes act uniformly at random (all envs together;
                                       // off-policy only: PPO learns from its own samples)
  // Probability that a training episode starts with the object held in the closed gripper
  // (HER paper Sec. 4.1: "start half of the training episodes from this state"); 0: never.
  // Evaluation episodes always start as the task does.
  double grasp_start = 0.0;
  // Critic check of the Bayesian selector's choice (DDPG, TD3, SAC): where it picks the Bayesian
  // network's action a_hat, a_hat is executed only if the agent's critic rates it at least as
  // high as the policy's a_pi, Q(s, a_hat) >= Q(s, a_pi); else a_pi. "off", "eval" (evaluation
  // episodes only) or "all" (training too).
  std::string critic_gate = "off";
  // What --bayes on does, as defaults for bayes_exploration, bayes_bonus and bayes_eval where
  // the config does not give them (ResolveBayesMechanism). "selector": the paper's reading, the
  // selector picks the executed action in training and test (replaced, 0, selector). "bonus":
  // the policy always acts, U_model is a decaying exploration bonus, the test is the policy's
  // (policy, 0.3, policy; off-policy only). "auto": bonus for DDPG, TD3 and SAC, selector for
  // PPO (no replay to carry a bonus). Resolved before the run's config.yaml is written.
  std::string bayes_mechanism = "auto";
  // How the selector meets exploration (DDPG, TD3, SAC). "replaced": it is asked about the
  // policy's exploring action a_pi and may replace it. "kept": it chooses between the policy's
  // mean action mu and the network's, and the policy's own perturbation a_pi - mu is added to
  // a Bayesian choice; a uniform random action (random_eps) always runs as drawn. "policy": the
  // policy's action always runs in training (the selector is asked only for the uncertainties,
  // as bayes_bonus needs them).
  std::string bayes_exploration = "replaced";
  // Exploration bonus from the Bayesian network's model uncertainty (off-policy, Bayes on).
  // Each training step's U_model (Eq. 8) over the running mean of U_model, capped at 2 and
  // halved, is the step's b_t in [0, 1], kept in the replay; a sampled reward becomes
  // min(0, r + beta_e b_t) with beta_e = bayes_bonus * max(0, 1 - e / bayes_bonus_episodes) at
  // training episode e. 0: off.
  double bayes_bonus = 0.0;
  int bayes_bonus_episodes = 1000;
  // Evaluation episodes of a Bayes run: "selector" (the mechanism's choice) or "policy" (the
  // policy alone, the selector not asked).
  std::string bayes_eval = "selector";
  int learning_starts = 1;   // episodes in the buffer before the first update
  int eval_every = 0;        // evaluate after every N training episodes but the last (0: never)
  int eval_episodes = 10;    // deterministic episodes per evaluation
  int record_every = 0;      // record every Nth training episode batch for video (0: none)
  bool record_eval = false;  // record every evaluation episode for video
  // With record_eval: the first N episodes of each evaluation (batches of num_envs, so whole
  // batches up to N); 0: all of them.
  int record_eval_episodes = 0;
  int stats_every = 1;     // publish training stats every N episode batches
  bool eval_data = false;  // also hand evaluation episodes' data to the observer
                           // (diagnostics only: the uncertainty service never sees it)
  // Training episodes between policy_snapshot_t messages (the networks of the algorithm's own
  // target, for bdrl-uncertainty's return_target critic / action_target policy), and one after
  // the first update; 0: none.
  int policy_snapshot_every = 0;
};

// HER's relabelling probability, 1 - 1/(1 + k); 0 with HER off.
inline double HerFutureP(const TrainerConfig& c) {
  return c.her ? 1.0 - 1.0 / (1.0 + c.her_k) : 0.0;
}

// Receives what the agent publishes; the LCM shell forwards it, tests record it.
class TrainerObserver {
 public:
  virtual ~TrainerObserver() = default;
  virtual void OnEpisode(const episode_summary_t& summary, const episode_data_t* data) = 0;
  virtual void OnTrainStats(const training_stats_t& stats) = 0;
  virtual void OnEvaluation(const evaluation_result_t& result) = 0;
  virtual void OnPolicySnapshot(const policy_snapshot_t& /*snapshot*/) {}
  // A batch's `count` partial episodes were discarded (EpisodesLostError, `reason`) and the
  // batch is run again; none of them was published or stored.
  virtual void OnEpisodesDiscarded(int /*count*/, const std::string& /*reason*/) {}
};

// Batches lost in a row (EpisodesLostError) before the trainer gives up with the error.
inline constexpr int kMaxLostBatches = 10;

// The networks of `target` and the normalisers' statistics as a policy_snapshot_t (counter:
// the update count). False when the algorithm has no action-value target (PPO).
bool MakePolicySnapshot(const TargetNetworks& target, const rl::ObservationNormalizer& obs_norm,
                        const rl::ObservationNormalizer& goal_norm, policy_snapshot_t* out);

class Trainer {
 public:
  // Exactly one of off_policy / on_policy is non-null: the one config.algorithm needs
  // (MakeLearner).
  Trainer(TrainerConfig config, VectorEnv& env, std::unique_ptr<OffPolicyAlgorithm> off_policy,
          std::unique_ptr<OnPolicyAlgorithm> on_policy, TrainerObserver* observer);
  Trainer(TrainerConfig config, VectorEnv& env, std::unique_ptr<Learner> learner,
          TrainerObserver* observer);
  ~Trainer();

  // Runs training episode batches until `episodes` are done (or `max_batches` more, if >= 0).
  void Train(int max_batches = -1);
  // Runs n deterministic episodes; publishes and returns the result.
  evaluation_result_t Evaluate(int n);

  // Stores an episode not collected by the policy (e.g. a scripted demonstration) in the replay
  // and updates the normalisers as for a collected one; no update, no message, no counters.
  void AddDemonstration(const rl::Episode& episode);
  double future_p() const { return HerFutureP(config_); }

  // Checkpoint: network and optimiser tensors, normalisers, counters, the random streams (the
  // trainer's and the algorithm's), the returns so far and the replay buffer, all exact, so a
  // run resumed at an episode boundary continues bit for bit as if it had not stopped (with
  // the Bayesian selector off: bdrl-uncertainty keeps its own state); and the record count and
  // timeline. Written atomically.
  void SaveCheckpoint(const std::string& path);
  // Throws std::runtime_error naming the file, also on a file of an older format. A checkpoint
  // written before records were numbered loads with a record count of 0.
  void LoadCheckpoint(const std::string& path);

  // Record numbering (episode_summary_t.record, .timeline, .timeline_start): every published
  // summary and evaluation result takes the next number. BeginTimeline starts a new timeline
  // at the current count: a new run at 0, a resumed one where its checkpoint stopped, so that
  // the logger drops what the earlier process published after that checkpoint. The id must be
  // larger than every earlier timeline of the run (the checkpoint's, timeline()).
  void BeginTimeline(int64_t timeline);
  // Numbers from 0 again: a resumed checkpoint whose records go to a run folder of their own.
  void RestartRecords() { records_ = 0; }
  int64_t records() const { return records_; }  // the next record's number
  int64_t timeline() const { return timeline_; }
  int64_t timeline_start() const { return timeline_start_; }

  int64_t episodes_done() const { return episodes_done_; }
  // Partial episodes discarded because their envs lost them (a restarted bdrl-sim), by this
  // process; never published, stored or counted in episodes_done().
  int64_t discarded_episodes() const { return discarded_episodes_; }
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
  int64_t gated_steps() const { return router_.gated_steps(); }
  // Whether training episode `episode` of this run starts grasped: a hash of (seed, episode)
  // against grasp_start, so it never draws from the trainer's random stream.
  bool StartsGrasped(int64_t episode) const;
  double elapsed_s() const;
  const TrainerConfig& config() const { return config_; }
  int input_dim() const { return spec_.obs_dim + spec_.goal_dim; }
  // Routes every non-random action through `selector` (the Bayesian mechanism); null: off.
  void set_action_selector(rl::ActionSelector* selector) { router_.set_selector(selector); }

 private:
  // Runs one batch of episodes; a batch whose envs lose their episodes is discarded and run
  // again from its reset (at most kMaxLostBatches times in a row).
  void RunEpisodes(bool evaluation, EpisodeBatch* batch);
  void RunBatch(bool evaluation, EpisodeBatch* batch);
  void ResetEnvs(bool evaluation, EpisodeBatch* batch);  // sizes the batch, seeds, resets
  void RecordStates(int t, EpisodeBatch* batch);         // the envs' state after step t
  void Route(bool evaluation, int t, EpisodeBatch* batch);
  // The mechanism's per-step diagnostics (EpisodeBatch); reference: what the selector was asked.
  void Diagnose(const std::vector<float>& reference, int t, EpisodeBatch* batch);
  void ExecuteActions(int t, EpisodeBatch* batch);
  LearnerContext context();
  void Publish(const EpisodeBatch& batch, bool evaluation);
  void PublishStats();
  void MaybePublishSnapshot();  // policy_snapshot_every

  TrainerConfig config_;
  VectorEnv& env_;
  VectorEnvSpec spec_;
  std::unique_ptr<Learner> learner_;
  TrainerObserver* observer_;
  BayesRouter router_;
  rl::ObservationNormalizer obs_norm_, goal_norm_;
  std::mt19937_64 rng_;
  std::unique_ptr<EpisodeBatch> batch_;
  std::vector<float> inputs_, scratch_obs_, actions_;
  bool kept_exploration_ = false, eval_policy_ = false;  // bayes_exploration, bayes_eval
  bool policy_exploration_ = false;                      // bayes_exploration "policy"
  std::vector<float> policy_, mean_;                     // a_pi and mu of the step being routed
  std::vector<int8_t> step_source_;                      // the routed step's sources
  std::vector<float> diag_inputs_, diag_actions_, diag_q_, diag_ref_q_;
  std::vector<double> actions_d_;
  int64_t episodes_done_ = 0, env_steps_ = 0, batches_ = 0, updates_ = 0;
  int64_t discarded_episodes_ = 0;
  int64_t records_ = 0, timeline_ = 0, timeline_start_ = 0;
  // Evaluations run so far in the run (checkpointed: video names number them from 1) and the
  // first episode within the current one of the batch being run.
  int64_t evaluations_ = 0;
  int32_t eval_episode_ = 0;
  int64_t snapshot_updates_ = -1, snapshot_episode_ = 0;  // of the last policy snapshot
  policy_snapshot_t snapshot_{};
  double start_s_ = 0.0, update_seconds_ = 0.0, env_seconds_ = 0.0;
  std::vector<double> returns_;
  std::vector<char> successes_;
};

}  // namespace bdrl::agent
