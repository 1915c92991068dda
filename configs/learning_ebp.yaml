# The session-4 settings that learn Push in 3000 episodes (docs/results.md): as
# learning_her.yaml (2 envs in lockstep, one gradient step per env step, batch 256, 3 x 256
# nets, tau 0.05, targets clipped to [-1/(1-gamma), 0]) plus energy-based prioritisation of the
# replayed episodes (Zhao & Tresp 2018: 80 % of draws pick an episode in proportion to the work
# done on the object), gamma 0.95 (rl-references pitfall 9), and for SAC DDPG+HER's 30 % of
# uniform random actions while exploring (its learned temperature alone explores too little).
envs: 2
episodes: 3000
her: true
her_k: 4
energy_priority: 0.8
energy_clip: 0.5
batch_size: 256
updates_per_step: 1.0
learning_starts: 10
random_episodes: 20
eval_every: 500
eval_episodes: 50
checkpoint_every: 500
sac:
  tau: 0.05
  gamma: 0.95
  random_eps: 0.3
ddpg:
  tau: 0.05
  gamma: 0.95
td3:
  tau: 0.05
  gamma: 0.95
