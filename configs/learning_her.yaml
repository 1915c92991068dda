# HER settings for the 3000-episode learning runs: 2 envs in lockstep,
# one gradient step per env step, batch 256, gamma 0.98, targets clipped to [-50, 0].
envs: 2
episodes: 3000
her: true
her_k: 4
batch_size: 256
updates_per_step: 1.0
learning_starts: 10
random_episodes: 20
eval_every: 500
eval_episodes: 50
checkpoint_every: 500
sac:
  tau: 0.05
ddpg:
  tau: 0.05
