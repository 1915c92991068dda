#include "uncertainty_service/uncertainty_options.h"

#include "rl/task_dims.h"

namespace bdrl::uncertainty {

void AddUncertaintyKeys(ConfigSchema* s, UncertaintyOptions* o) {
  s->Add("uncertainty.state_dim", &o->state_dim, "[observation, goal] length; 0: from the task");
  s->Add("uncertainty.mc_samples", &o->mc_samples, "T dropout samples per estimate");
  s->Add("uncertainty.fixed_dropout", &o->fixed_dropout,
         "keep the dropout rate fixed instead of learning it (concrete dropout)");
  s->Add("uncertainty.dropout", &o->dropout, "dropout rate p (initial, if learned)");
  s->Add("uncertainty.warmup_episodes", &o->warmup_episodes,
         "N_warm: policy actions until trained on this many episodes");
  s->Add("uncertainty.warmup_updates", &o->warmup_updates, "updates before the selector acts");
  s->Add("uncertainty.hidden", &o->hidden, "B_phi trunk hidden sizes");
  s->Add("uncertainty.return_hidden", &o->return_hidden, "return head hidden units");
  s->Add("uncertainty.batch_size", &o->batch_size, "transitions per B_phi update");
  s->Add("uncertainty.updates_per_episode", &o->updates_per_episode,
         "B_phi update budget per episode seen (0: unlimited, not with bayes_lockstep)");
  s->Add("uncertainty.lockstep_gap", &o->lockstep_gap,
         "seconds to wait for a missing episode before skipping it (bayes_lockstep)");
  s->Add("uncertainty.lockstep_wait", &o->lockstep_wait,
         "seconds a request waits for its snapshot (bayes_lockstep)");
  s->Add("uncertainty.stats_every", &o->stats_every, "episodes between BAYES_TRAIN messages");
  s->Add("uncertainty.selector", &o->selector,
         "lower (confidence bound, pessimistic), upper (optimistic) or thompson (one dropout "
         "sample per episode, acted on greedily)");
  s->Add("uncertainty.kappa", &o->kappa, "weight of the spread over dropout samples in the score");
  s->Add("uncertainty.margin", &o->margin,
         "m: a Bayesian action must beat the policy's by this advantage (return units)");
  s->Add("uncertainty.return_target", &o->return_target,
         "mc (Monte-Carlo return-to-go) or critic (the agent's bootstrapped target) for the "
         "return head");
  s->Add("uncertainty.action_target", &o->action_target,
         "executed (return-weighted executed actions) or policy (the policy's action) for the "
         "action head");
  s->Add("uncertainty.snapshot_every", &o->snapshot_every,
         "training episodes between the agent's policy snapshots (return_target critic, "
         "action_target policy)");
}

void AddRunKeys(ConfigSchema* s, RunKeys* k) {
  s->Add("task", &k->task, "the run's task");
  s->Add("runs_dir", &k->runs_dir, "parent folder of run folders");
  s->Add("run_name", &k->run_name, "the run's folder; serve only this run");
  s->Add("seed", &k->seed, "network init, training draws and dropout masks");
  s->Add("bayes", &k->bayes, "the run routes actions through bdrl-uncertainty");
  s->Add("her", &k->her, "replay with hindsight relabelling, as the agent");
  s->Add("her_k", &k->her_k, "HER future goals per real goal, as the agent");
  s->Add("energy_priority", &k->energy_priority.fraction, "EBP fraction, as the agent");
  s->Add("energy_clip", &k->energy_priority.clip, "EBP per-step energy clip, as the agent");
  s->Add("checkpoint_every", &k->checkpoint_every, "episodes between checkpoints");
  s->Add("bayes_lockstep", &k->bayes_lockstep, "deterministic lockstep service");
}

void ReadRunConfig(const std::string& path, RunKeys* keys, UncertaintyOptions* u) {
  ConfigSchema schema;
  AddRunKeys(&schema, keys);
  AddUncertaintyKeys(&schema, u);
  schema.ApplyOwn(LoadConfigFile(path), "uncertainty.");
  ValidateUncertaintyOptions(*u, keys->bayes && keys->bayes_lockstep);
}

void ValidateUncertaintyOptions(const UncertaintyOptions& u, bool lockstep) {
  const auto require = [](bool ok, const std::string& key, const std::string& why) {
    if (!ok) throw ConfigError("bad value for key 'uncertainty." + key + "': " + why);
  };
  require(u.state_dim == 0 || (u.state_dim >= 4 && u.state_dim <= 4096), "state_dim",
          "must be 0 or in 4..4096");
  require(u.mc_samples >= 1 && u.mc_samples <= 1000, "mc_samples", "must be in 1..1000");
  require(u.dropout >= 0.0f && u.dropout <= 0.95f, "dropout", "must be in [0, 0.95]");
  require(u.warmup_episodes >= 0, "warmup_episodes", "must be >= 0");
  require(u.warmup_updates >= 0, "warmup_updates", "must be >= 0");
  require(!u.hidden.empty() && u.hidden.size() <= 8, "hidden", "must have 1..8 sizes");
  require(u.return_hidden >= 1 && u.return_hidden <= 4096, "return_hidden", "must be in 1..4096");
  require(u.batch_size >= 1 && u.batch_size <= 65536, "batch_size", "must be in 1..65536");
  require(u.updates_per_episode >= 0, "updates_per_episode", "must be >= 0");
  require(u.updates_per_episode > 0 || !lockstep, "updates_per_episode",
          "bayes_lockstep needs a budget > 0");
  require(u.lockstep_gap >= 0 && u.lockstep_gap <= 60, "lockstep_gap", "must be in [0, 60]");
  require(u.lockstep_wait >= 0 && u.lockstep_wait <= 60, "lockstep_wait", "must be in [0, 60]");
  require(u.stats_every >= 1, "stats_every", "must be >= 1");
  require(u.selector == "lower" || u.selector == "upper" || u.selector == "thompson", "selector",
          "must be lower, upper or thompson");
  require(u.kappa >= 0.0f && u.kappa <= 100.0f, "kappa", "must be in [0, 100]");
  require(u.margin >= -100.0f && u.margin <= 100.0f, "margin", "must be in [-100, 100]");
  require(u.return_target == "mc" || u.return_target == "critic", "return_target",
          "must be mc or critic");
  require(u.action_target == "executed" || u.action_target == "policy", "action_target",
          "must be executed or policy");
  require(u.snapshot_every >= 1 && u.snapshot_every <= 100000, "snapshot_every",
          "must be in 1..100000");
}

int TaskStateDim(const std::string& task) {
  const rl::TaskDims* dims = rl::FindTaskDims(task);
  return dims == nullptr ? 0 : dims->state_dim();
}

UncertaintySettings ResolveUncertainty(const RunKeys& a, const UncertaintyOptions& u) {
  UncertaintySettings r;
  UncertaintyServerConfig& c = r.server;
  c.network.state_dim = u.state_dim != 0 ? u.state_dim : TaskStateDim(a.task);
  if (c.network.state_dim == 0) {
    throw ConfigError("bad value for key 'task': no state length known for '" + a.task +
                      "' (set uncertainty.state_dim)");
  }
  c.estimator.mc_samples = u.mc_samples;
  c.estimator.upper_bound = u.selector == "upper";
  c.estimator.thompson = u.selector == "thompson";
  c.selector.greedy = u.selector == "thompson";
  c.estimator.kappa = u.kappa;
  c.selector.kappa = u.kappa;
  c.selector.advantage_margin = u.margin;
  c.network.concrete_dropout = !u.fixed_dropout;
  c.network.dropout = u.dropout;
  c.warmup_episodes = u.warmup_episodes;
  c.warmup_updates = u.warmup_updates;
  c.network.hidden = u.hidden;
  c.network.return_hidden = u.return_hidden;
  c.trainer.batch_size = u.batch_size;
  c.trainer.critic_return_target = u.return_target == "critic";
  c.trainer.policy_action_target = u.action_target == "policy";
  // B_phi replays as the agent does: HER's k (0 without HER) and, with HER, the EBP draws.
  c.trainer.her_k = a.her ? a.her_k : 0;
  if (a.her && a.energy_priority.fraction > 0.0) {
    c.trainer.energy_priority.fraction = a.energy_priority.fraction;
    c.trainer.energy_priority.clip = a.energy_priority.clip;
  }
  c.seed = static_cast<uint64_t>(a.seed);
  c.run_id = a.run_name;
  if (!a.run_name.empty()) r.checkpoint = a.runs_dir + "/" + a.run_name + "/bayes.bnn";
  r.checkpoint_every = a.checkpoint_every;
  r.stats_every = u.stats_every;
  r.updates_per_episode = u.updates_per_episode;
  r.lockstep = a.bayes_lockstep;
  r.lockstep_config.gap_s = u.lockstep_gap;
  r.lockstep_config.wait_s = u.lockstep_wait;
  r.lockstep_config.updates_per_episode = u.updates_per_episode;
  return r;
}

}  // namespace bdrl::uncertainty
