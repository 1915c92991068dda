# The 15-minute run of issue 6: SAC + Bayes + HER on FetchPush, 3000 episodes, on 2 cores. As
# learning_ebp.yaml (EBP 0.8, gamma 0.95, SAC with 30 % uniform random actions) with 0.4 updates per
# env step, as baselines' single-worker HER (40 batches per 2 x 50 steps).
task: FetchPush
algorithm: sac
bayes: true
envs: 2
episodes: 3000
her: true
her_k: 4
energy_priority: 0.8
energy_clip: 0.5
batch_size: 256
updates_per_step: 0.4
learning_starts: 10
random_episodes: 20
eval_every: 500
eval_episodes: 50
checkpoint_every: 500
sac:
  tau: 0.05
  gamma: 0.95
  random_eps: 0.3
