# The settings that learn Push in 3000 episodes (docs/results.md): as
# learning_her.yaml (2 envs in lockstep, one gradient step per env step, batch 256, 3 x 256
# nets, tau 0.05, targets clipped to [-1/(1-gamma), 0]) plus energy-based prioritisation of the
# replayed episodes (Zhao & Tresp 2018: 80 % of draws pick an episode in proportion to the work
# done on the object), gamma 0.95 (SAC+HER on sparse Push learns better than with 0.98), and
# for SAC DDPG+HER's 30 % of uniform random actions while exploring (its learned temperature
# alone explores too little).
# TD3 explores as DDPG+HER too (N(0, 0.2) then 30 % uniform actions): with the paper's N(0, 0.1)
# alone it learned Push to 20 % (seed 1, 0.4 updates per step), where DDPG reached 88 %.
include: learning_her.yaml
energy_priority: 0.8
energy_clip: 0.5
sac:
  gamma: 0.95
  random_eps: 0.3
ddpg:
  gamma: 0.95
td3:
  tau: 0.05
  gamma: 0.95
  exploration_noise: 0.2
  random_eps: 0.3
# PPO: 8 episode batches of the 2 envs per rollout, 800 steps per update (on 100 steps, 10
# epochs of minibatch 64 fit noise; docs/results.md, "PPO").
ppo:
  rollout_batches: 8
