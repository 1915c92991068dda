#include "agent_service/agent_options.h"

#include <cctype>
#include <cmath>

namespace bdrl::agent {
namespace {

void AddNetwork(ConfigSchema& s, const std::string& p, std::vector<int>* hidden, float* gamma,
                float* tau) {
  s.Add(p + ".hidden", hidden, "hidden layer sizes");
  s.Add(p + ".gamma", gamma, "discount; 1 - 1/T = 0.98 for Fetch");
  if (tau != nullptr) s.Add(p + ".tau", tau, "Polyak rate per target update");
}

// The spellings sim::ParseTask accepts for PickAndPlace (this library stays free of MuJoCo).
bool IsPickAndPlace(const std::string& task) {
  std::string key;
  for (char c : task) {
    if (c != '_') key += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  return key == "fetchpickandplace" || key == "pickandplace";
}

}  // namespace

ConfigSchema MakeAgentSchema(AgentOptions* o) {
  ConfigSchema s;
  s.Add("task", &o->task, "FetchReach, FetchPush, FetchPickAndPlace or FetchSlide");
  s.Add("reward_type", &o->reward_type,
        "sparse (-1 until within 5 cm, the paper's tasks) or dense (-distance; not with Bayes)");
  s.Add("envs", &o->envs, "envs stepped in lockstep");
  s.Add("env_id_offset", &o->env_id_offset, "first env id on the sim network");
  s.Add("runs_dir", &o->runs_dir, "parent folder of run folders");
  s.Add("run_name", &o->run_name, "empty: task__algorithm[_bayes]__seed__<UTC start time>");
  s.Add("checkpoint_every", &o->checkpoint_every, "training episodes between checkpoints");
  s.Add("sim_timeout_ms", &o->sim_timeout_ms, "wait per attempt for a bdrl-sim reply");
  s.Add("sim_attempts", &o->sim_attempts, "attempts before giving up on an env");
  s.Add("bayes_timeout_ms", &o->bayes_timeout_ms, "wait for bdrl-uncertainty per step");
  s.Add("bayes_lockstep", &o->bayes_lockstep,
        "deterministic Bayes replies (bdrl-uncertainty --lockstep): same seed, same run");
  s.Add("bayes_lockstep_timeout_ms", &o->bayes_lockstep_timeout_ms,
        "wait per step for a lockstep reply (then bayes_timeout_ms until it answers again)");

  TrainerConfig& t = o->trainer;
  s.Add("algorithm", &t.algorithm, "ddpg, td3, sac or ppo");
  s.Add("bayes", &t.bayes, "route actions through bdrl-uncertainty");
  s.Add("seed", &t.seed, "fixes env sampling, init and exploration");
  s.Add("episodes", &t.episodes, "training episodes in total");
  s.Add("her", &t.her, "hindsight relabelling (off-policy algorithms)");
  s.Add("her_k", &t.her_k, "future goals per real goal: p = 1 - 1/(1+k)");
  s.Add("energy_priority", &t.energy_priority.fraction,
        "fraction of draws by trajectory energy (EBP; 0: uniform)");
  s.Add("energy_clip", &t.energy_priority.clip, "EBP per-step energy clip");
  s.Add("batch_size", &t.batch_size, "minibatch per update");
  s.Add("buffer_size", &t.buffer_size, "replay capacity, transitions");
  s.Add("updates_per_step", &t.updates_per_step, "update-to-data ratio");
  s.Add("random_episodes", &t.random_episodes, "first episodes with uniform random actions");
  s.Add("grasp_start", &t.grasp_start,
        "share of training episodes starting with the object grasped (HER paper; PickAndPlace)");
  s.Add("learning_starts", &t.learning_starts, "episodes stored before the first update");
  s.Add("eval_every", &t.eval_every, "training episodes between evaluations (0: none)");
  s.Add("eval_episodes", &t.eval_episodes, "deterministic episodes per evaluation");
  s.Add("record_every", &t.record_every, "record every Nth episode batch for video (0: none)");
  s.Add("record_eval", &t.record_eval, "record every evaluation episode for video");
  s.Add("record_eval_episodes", &t.record_eval_episodes,
        "with record_eval: the first N episodes of each evaluation only (0: all)");
  s.Add("stats_every", &t.stats_every, "episode batches between training stats");
  s.Add("critic_gate", &t.critic_gate,
        "execute a Bayesian action only if the critic rates it >= the policy's: off, eval, all");
  s.Add("bayes_mechanism", &t.bayes_mechanism,
        "what --bayes on does where bayes_exploration, bayes_bonus, bayes_eval are not given: "
        "selector (the paper's: it picks the executed action, replaced/0/selector), bonus (the "
        "policy acts, U_model a decaying reward bonus, tested alone: policy/0.3/policy; "
        "off-policy), auto (bonus for ddpg, td3, sac; selector for ppo)");
  s.Add("bayes_exploration", &t.bayes_exploration,
        "replaced: the selector sees the policy's exploring action and may replace it; kept: it "
        "chooses between the policy's mean action and the network's, and the policy's own noise "
        "and random actions are added to whichever runs (off-policy algorithms); policy: the "
        "policy's action always runs in training, the selector is asked for the uncertainties");
  s.Add("bayes_bonus", &t.bayes_bonus,
        "exploration bonus: weight of the step's normalised U_model in the replayed reward "
        "min(0, r + w b_t) (off-policy, Bayes on; 0: off)");
  s.Add("bayes_bonus_episodes", &t.bayes_bonus_episodes,
        "training episodes over which the bonus weight decays linearly to 0");
  s.Add("bayes_eval", &t.bayes_eval,
        "evaluation episodes of a Bayes run: selector (the mechanism's choice) or policy (the "
        "policy alone)");

  AddNetwork(s, "ddpg", &o->ddpg.hidden, &o->ddpg.gamma, &o->ddpg.tau);
  s.Add("ddpg.target_every", &o->ddpg.target_every, "updates between target moves (baselines: 40)");
  s.Add("ddpg.actor_lr", &o->ddpg.actor_lr, "");
  s.Add("ddpg.critic_lr", &o->ddpg.critic_lr, "");
  s.Add("ddpg.action_l2", &o->ddpg.action_l2, "actor penalty on mean(pi^2)");
  s.Add("ddpg.noise_eps", &o->ddpg.noise_eps, "Gaussian exploration std");
  s.Add("ddpg.random_eps", &o->ddpg.random_eps, "probability of a uniform random action");
  s.Add("ddpg.clip_target", &o->ddpg.clip_target, "clip targets to [-1/(1-gamma), 0]");

  AddNetwork(s, "td3", &o->td3.hidden, &o->td3.gamma, &o->td3.tau);
  s.Add("td3.actor_lr", &o->td3.actor_lr, "");
  s.Add("td3.critic_lr", &o->td3.critic_lr, "");
  s.Add("td3.policy_delay", &o->td3.policy_delay, "critic updates per actor/target update");
  s.Add("td3.target_noise", &o->td3.target_noise, "target policy smoothing std");
  s.Add("td3.target_noise_clip", &o->td3.target_noise_clip, "smoothing noise clip");
  s.Add("td3.exploration_noise", &o->td3.exploration_noise, "Gaussian exploration std");
  s.Add("td3.random_eps", &o->td3.random_eps, "probability of a uniform random action");
  s.Add("td3.action_l2", &o->td3.action_l2, "actor penalty on mean(pi^2)");
  s.Add("td3.clip_target", &o->td3.clip_target, "clip targets to [-1/(1-gamma), 0]");

  AddNetwork(s, "sac", &o->sac.hidden, &o->sac.gamma, &o->sac.tau);
  s.Add("sac.target_every", &o->sac.target_every, "updates between target moves");
  s.Add("sac.actor_lr", &o->sac.actor_lr, "");
  s.Add("sac.critic_lr", &o->sac.critic_lr, "");
  s.Add("sac.alpha_lr", &o->sac.alpha_lr, "");
  s.Add("sac.learn_alpha", &o->sac.learn_alpha, "learned temperature");
  s.Add("sac.initial_alpha", &o->sac.initial_alpha, "temperature at start (fixed if not learned)");
  s.Add("sac.target_entropy", &o->sac.target_entropy, "0: -action_dim");
  s.Add("sac.log_std_min", &o->sac.log_std_min, "");
  s.Add("sac.log_std_max", &o->sac.log_std_max, "");
  s.Add("sac.random_eps", &o->sac.random_eps, "probability of a uniform random action");
  s.Add("sac.clip_target", &o->sac.clip_target, "clip targets to [-1/(1-gamma), 0]");
  s.Add("sac.quantiles", &o->sac.quantiles, "TQC quantiles per critic (0: SAC's scalar twins)");
  s.Add("sac.drop_per_net", &o->sac.drop_per_net, "TQC target quantiles dropped per critic");

  AddNetwork(s, "ppo", &o->ppo.hidden, &o->ppo.gamma, nullptr);
  s.Add("ppo.lr", &o->ppo.lr, "");
  s.Add("ppo.gae_lambda", &o->ppo.gae_lambda, "");
  s.Add("ppo.clip_range", &o->ppo.clip_range, "");
  s.Add("ppo.clip_range_vf", &o->ppo.clip_range_vf, "0: no value clipping");
  s.Add("ppo.vf_coef", &o->ppo.vf_coef, "");
  s.Add("ppo.ent_coef", &o->ppo.ent_coef, "");
  s.Add("ppo.max_grad_norm", &o->ppo.max_grad_norm, "");
  s.Add("ppo.num_epochs", &o->ppo.num_epochs, "");
  s.Add("ppo.minibatch_size", &o->ppo.minibatch_size, "");
  s.Add("ppo.log_std_init", &o->ppo.log_std_init, "");
  s.Add("ppo.normalize_advantage", &o->ppo.normalize_advantage, "");
  s.Add("ppo.foreign_actions", &o->ppo.foreign_actions,
        "actions the Bayesian selector chose: exclude (from the surrogate), surrogate, or "
        "trace_cut (V-trace weight 0: out of surrogate and value loss, GAE trace cut)");
  s.Add("ppo.rollout_batches", &o->ppo.rollout_batches,
        "episode batches (of all envs) per rollout: T x envs x this many steps per update");
  return s;
}

void ValidateAgentOptions(const AgentOptions& o) {
  const auto require = [](bool ok, const std::string& key, const std::string& why) {
    if (!ok) throw ConfigError("bad value for key '" + key + "': " + why);
  };
  const std::string& a = o.trainer.algorithm;
  require(a == "ddpg" || a == "td3" || a == "sac" || a == "ppo", "algorithm",
          "'" + a + "' is not ddpg, td3, sac or ppo");
  require(o.envs >= 1 && o.envs <= 256, "envs", "must be in 1..256");
  require(o.reward_type == "sparse" || o.reward_type == "dense", "reward_type",
          "must be sparse or dense");
  // bdrl-uncertainty relabels and bins returns for the sparse reward only.
  require(o.reward_type == "sparse" || !o.trainer.bayes, "reward_type", "dense needs bayes off");
  require(o.env_id_offset >= 0, "env_id_offset", "must be >= 0");
  require(o.trainer.episodes >= 0, "episodes", "must be >= 0");
  require(o.trainer.batch_size >= 1, "batch_size", "must be >= 1");
  require(o.trainer.buffer_size >= 50, "buffer_size", "must hold one episode");
  require(o.trainer.updates_per_step >= 0, "updates_per_step", "must be >= 0");
  require(o.trainer.her_k >= 0, "her_k", "must be >= 0");
  require(o.trainer.energy_priority.fraction >= 0 && o.trainer.energy_priority.fraction <= 1,
          "energy_priority", "must be in [0, 1]");
  require(o.trainer.energy_priority.clip > 0, "energy_clip", "must be > 0");
  require(o.trainer.eval_episodes >= 1, "eval_episodes", "must be >= 1");
  require(o.trainer.record_eval_episodes >= 0, "record_eval_episodes", "must be >= 0");
  const std::string& gate = o.trainer.critic_gate;
  require(gate == "off" || gate == "eval" || gate == "all", "critic_gate",
          "'" + gate + "' is not off, eval or all");
  require(gate == "off" || a != "ppo", "critic_gate", "PPO has no action-value critic");
  require(o.ppo.foreign_actions == "exclude" || o.ppo.foreign_actions == "surrogate" ||
              o.ppo.foreign_actions == "trace_cut",
          "ppo.foreign_actions", "must be exclude, surrogate or trace_cut");
  require(o.ppo.rollout_batches >= 1 && o.ppo.rollout_batches <= 4096, "ppo.rollout_batches",
          "must be in 1..4096");
  const std::string& mechanism = o.trainer.bayes_mechanism;
  require(mechanism == "auto" || mechanism == "selector" || mechanism == "bonus", "bayes_mechanism",
          "'" + mechanism + "' is not auto, selector or bonus");
  require(mechanism != "bonus" || a != "ppo", "bayes_mechanism",
          "bonus needs an off-policy algorithm's replay (PPO: selector)");
  const std::string& explore = o.trainer.bayes_exploration;
  require(explore == "replaced" || explore == "kept" || explore == "policy", "bayes_exploration",
          "must be replaced, kept or policy");
  require(explore != "kept" || a != "ppo", "bayes_exploration",
          "kept needs an off-policy algorithm's mean action");
  const double bonus = o.trainer.bayes_bonus;
  require(std::isfinite(bonus) && bonus >= 0 && bonus <= 1, "bayes_bonus", "must be in [0, 1]");
  require(bonus == 0 || o.trainer.bayes, "bayes_bonus", "needs bayes on (it uses U_model)");
  require(bonus == 0 || a != "ppo", "bayes_bonus", "needs an off-policy algorithm's replay");
  require(o.trainer.bayes_bonus_episodes >= 1, "bayes_bonus_episodes", "must be >= 1");
  require(o.trainer.bayes_eval == "selector" || o.trainer.bayes_eval == "policy", "bayes_eval",
          "must be selector or policy");
  require(o.trainer.grasp_start >= 0 && o.trainer.grasp_start <= 1, "grasp_start",
          "must be in [0, 1]");
  require(o.trainer.grasp_start == 0 || IsPickAndPlace(o.task), "grasp_start",
          "needs the task with free fingers, FetchPickAndPlace, not '" + o.task + "'");
  require(o.sac.quantiles >= 0, "sac.quantiles", "must be >= 0");
  require(o.sac.quantiles == 0 || (o.sac.drop_per_net >= 0 && o.sac.drop_per_net < o.sac.quantiles),
          "sac.drop_per_net", "must be in [0, sac.quantiles)");
  require(o.checkpoint_every >= 0, "checkpoint_every", "must be >= 0");
  require(o.sim_timeout_ms >= 1 && o.sim_attempts >= 1, "sim_timeout_ms", "must be >= 1");
  require(o.bayes_timeout_ms >= 1, "bayes_timeout_ms", "must be >= 1");
  require(o.bayes_lockstep_timeout_ms >= 1, "bayes_lockstep_timeout_ms", "must be >= 1");
}

void ResolveBayesMechanism(const FlatConfig& given, AgentOptions* o) {
  TrainerConfig& t = o->trainer;
  if (!t.bayes) return;  // a plain run keeps every key as it was
  std::string& mechanism = t.bayes_mechanism;
  if (mechanism == "auto") mechanism = t.algorithm == "ppo" ? "selector" : "bonus";
  if (mechanism != "bonus") return;  // "selector" is the keys' own defaults; others: Validate
  // The screened `bonus` variant (docs/bayes_study.md): beta_0 0.3 over 1000 episodes.
  if (given.count("bayes_exploration") == 0) t.bayes_exploration = "policy";
  if (given.count("bayes_bonus") == 0) t.bayes_bonus = 0.3;
  if (given.count("bayes_eval") == 0) t.bayes_eval = "policy";
}

AlgorithmPair MakeAlgorithm(const AgentOptions& o, int input_dim, int action_dim) {
  const uint64_t seed = static_cast<uint64_t>(o.trainer.seed);
  AlgorithmPair p;
  const std::string& a = o.trainer.algorithm;
  if (a == "ddpg") p.off_policy = std::make_unique<Ddpg>(input_dim, action_dim, o.ddpg, seed);
  if (a == "td3") p.off_policy = std::make_unique<Td3>(input_dim, action_dim, o.td3, seed);
  if (a == "sac")
    p.off_policy = MakeSacOrTqc(input_dim, action_dim, o.sac, seed);  // TQC: quantiles
  if (a == "ppo") p.on_policy = std::make_unique<Ppo>(input_dim, action_dim, o.ppo, seed);
  if (!p.off_policy && !p.on_policy) throw ConfigError("unknown algorithm '" + a + "'");
  return p;
}

}  // namespace bdrl::agent
