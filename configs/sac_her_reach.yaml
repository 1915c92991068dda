# SAC + HER on FetchReach: the README's main job, solved in a few hundred episodes.
task: FetchReach
algorithm: sac
seed: 1
episodes: 300
envs: 2
her: true
her_k: 4
batch_size: 256
updates_per_step: 0.5
learning_starts: 2
eval_every: 50
eval_episodes: 10
checkpoint_every: 100
sac:
  gamma: 0.98
  tau: 0.05
