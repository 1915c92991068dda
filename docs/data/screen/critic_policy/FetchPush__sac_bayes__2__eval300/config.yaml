# effective configuration (flat keys; sections are the prefixes)
algorithm: "sac"  # ddpg, td3, sac or ppo
batch_size: 256  # minibatch per update
bayes: true  # route actions through bdrl-uncertainty
bayes_bonus: 0  # exploration bonus: weight of the step's normalised U_model in the replayed reward min(0, r + w b_t) (off-policy, Bayes on; 0: off)
bayes_bonus_episodes: 1000  # training episodes over which the bonus weight decays linearly to 0
bayes_eval: "selector"  # evaluation episodes of a Bayes run: selector (the mechanism's choice) or policy (the policy alone)
bayes_exploration: "replaced"  # replaced: the selector sees the policy's exploring action and may replace it; kept: it chooses between the policy's mean action and the network's, and the policy's own noise and random actions are added to whichever runs (off-policy algorithms); policy: the policy's action always runs in training, the selector is asked for the uncertainties
bayes_lockstep: true  # deterministic Bayes replies (bdrl-uncertainty --lockstep): same seed, same run
bayes_lockstep_timeout_ms: 10000  # wait per step for a lockstep reply (then bayes_timeout_ms until it answers again)
bayes_mechanism: "selector"  # what --bayes on does where bayes_exploration, bayes_bonus, bayes_eval are not given: selector (the paper's: it picks the executed action, replaced/0/selector), bonus (the policy acts, U_model a decaying reward bonus, tested alone: policy/0.3/policy; off-policy), auto (bonus for ddpg, td3, sac; selector for ppo)
bayes_timeout_ms: 20  # wait for bdrl-uncertainty per step
buffer_size: 1000000  # replay capacity, transitions
checkpoint_every: 500  # training episodes between checkpoints
critic_gate: "off"  # execute a Bayesian action only if the critic rates it >= the policy's: off, eval, all
ddpg.action_l2: 1  # actor penalty on mean(pi^2)
ddpg.actor_lr: 0.00100000005
ddpg.clip_target: true  # clip targets to [-1/(1-gamma), 0]
ddpg.critic_lr: 0.00100000005
ddpg.gamma: 0.949999988  # discount; 1 - 1/T = 0.98 for Fetch
ddpg.hidden: [256, 256, 256]  # hidden layer sizes
ddpg.noise_eps: 0.200000003  # Gaussian exploration std
ddpg.random_eps: 0.300000012  # probability of a uniform random action
ddpg.target_every: 1  # updates between target moves (baselines: 40)
ddpg.tau: 0.0500000007  # Polyak rate per target update
energy_clip: 0.5  # EBP per-step energy clip
energy_priority: 0.8  # fraction of draws by trajectory energy (EBP; 0: uniform)
env_id_offset: 0  # first env id on the sim network
envs: 2  # envs stepped in lockstep
episodes: 3000  # training episodes in total
eval_episodes: 50  # deterministic episodes per evaluation
eval_every: 500  # training episodes between evaluations (0: none)
grasp_start: 0  # share of training episodes starting with the object grasped (HER paper; PickAndPlace)
her: true  # hindsight relabelling (off-policy algorithms)
her_k: 4  # future goals per real goal: p = 1 - 1/(1+k)
learning_starts: 10  # episodes stored before the first update
ppo.clip_range: 0.200000003
ppo.clip_range_vf: 0  # 0: no value clipping
ppo.ent_coef: 0
ppo.foreign_actions: "exclude"  # actions the Bayesian selector chose: exclude (from the surrogate), surrogate, or trace_cut (V-trace weight 0: out of surrogate and value loss, GAE trace cut)
ppo.gae_lambda: 0.949999988
ppo.gamma: 0.980000019  # discount; 1 - 1/T = 0.98 for Fetch
ppo.hidden: [64, 64]  # hidden layer sizes
ppo.log_std_init: 0
ppo.lr: 0.000300000014
ppo.max_grad_norm: 0.5
ppo.minibatch_size: 64
ppo.normalize_advantage: true
ppo.num_epochs: 10
ppo.rollout_batches: 8  # episode batches (of all envs) per rollout: T x envs x this many steps per update
ppo.vf_coef: 0.5
random_episodes: 20  # first episodes with uniform random actions
record_eval: false  # record every evaluation episode for video
record_eval_episodes: 0  # with record_eval: the first N episodes of each evaluation only (0: all)
record_every: 0  # record every Nth episode batch for video (0: none)
render.max_queue: 256  # recorded episodes waiting to render; more are dropped whole
render.nice: 10  # nice value of bdrl-render's render thread (0: unchanged)
reward_type: "sparse"  # sparse (-1 until within 5 cm, the paper's tasks) or dense (-distance; not with Bayes)
run_name: "FetchPush__sac_bayes__2__eval300"  # empty: task__algorithm[_bayes]__seed__<UTC start time>
runs_dir: "/work/study/screen2/critic_policy"  # parent folder of run folders
sac.actor_lr: 0.00100000005
sac.alpha_lr: 0.00100000005
sac.clip_target: true  # clip targets to [-1/(1-gamma), 0]
sac.critic_lr: 0.00100000005
sac.drop_per_net: 2  # TQC target quantiles dropped per critic
sac.gamma: 0.949999988  # discount; 1 - 1/T = 0.98 for Fetch
sac.hidden: [256, 256, 256]  # hidden layer sizes
sac.initial_alpha: 1  # temperature at start (fixed if not learned)
sac.learn_alpha: true  # learned temperature
sac.log_std_max: 2
sac.log_std_min: -20
sac.quantiles: 0  # TQC quantiles per critic (0: SAC's scalar twins)
sac.random_eps: 0.300000012  # probability of a uniform random action
sac.target_entropy: 0  # 0: -action_dim
sac.target_every: 1  # updates between target moves
sac.tau: 0.0500000007  # Polyak rate per target update
seed: 2  # fixes env sampling, init and exploration
sim_attempts: 30  # attempts before giving up on an env
sim_timeout_ms: 100  # wait per attempt for a bdrl-sim reply
stats_every: 1  # episode batches between training stats
task: "FetchPush"  # FetchReach, FetchPush, FetchPickAndPlace or FetchSlide
td3.action_l2: 0  # actor penalty on mean(pi^2)
td3.actor_lr: 0.00100000005
td3.clip_target: true  # clip targets to [-1/(1-gamma), 0]
td3.critic_lr: 0.00100000005
td3.exploration_noise: 0.200000003  # Gaussian exploration std
td3.gamma: 0.949999988  # discount; 1 - 1/T = 0.98 for Fetch
td3.hidden: [256, 256, 256]  # hidden layer sizes
td3.policy_delay: 2  # critic updates per actor/target update
td3.random_eps: 0.300000012  # probability of a uniform random action
td3.target_noise: 0.200000003  # target policy smoothing std
td3.target_noise_clip: 0.5  # smoothing noise clip
td3.tau: 0.0500000007  # Polyak rate per target update
uncertainty.action_target: "policy"  # executed (return-weighted executed actions) or policy (the policy's action) for the action head
uncertainty.batch_size: 256  # transitions per B_phi update
uncertainty.dropout: 0.100000001  # dropout rate p (initial, if learned)
uncertainty.fixed_dropout: false  # keep the dropout rate fixed instead of learning it (concrete dropout)
uncertainty.hidden: [256, 256]  # B_phi trunk hidden sizes
uncertainty.kappa: 1  # weight of the spread over dropout samples in the score
uncertainty.lockstep_gap: 0.5  # seconds to wait for a missing episode before skipping it (bayes_lockstep)
uncertainty.lockstep_wait: 5  # seconds a request waits for its snapshot (bayes_lockstep)
uncertainty.margin: 1  # m: a Bayesian action must beat the policy's by this advantage (return units)
uncertainty.mc_samples: 20  # T dropout samples per estimate
uncertainty.return_hidden: 64  # return head hidden units
uncertainty.return_target: "critic"  # mc (Monte-Carlo return-to-go) or critic (the agent's bootstrapped target) for the return head
uncertainty.selector: "lower"  # lower (confidence bound, pessimistic), upper (optimistic) or thompson (one dropout sample per episode, acted on greedily)
uncertainty.snapshot_every: 50  # training episodes between the agent's policy snapshots (return_target critic, action_target policy)
uncertainty.state_dim: 0  # [observation, goal] length; 0: from the task
uncertainty.stats_every: 5  # episodes between BAYES_TRAIN messages
uncertainty.updates_per_episode: 50  # B_phi update budget per episode seen (0: unlimited, not with bayes_lockstep)
uncertainty.warmup_episodes: 20  # N_warm: policy actions until trained on this many episodes
uncertainty.warmup_updates: 100  # updates before the selector acts
updates_per_step: 0.4  # update-to-data ratio
