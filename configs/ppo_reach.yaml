# PPO on sparse FetchReach, the setting that learns it: 16 envs in lockstep, so each update
# sees a rollout of 16 x 50 = 800 steps (the grid's 2 envs give 100, on which 10 epochs of
# minibatch 64 overfit noise and Reach stays near 20 %). 20000 episodes = 1M env steps.
include: learning_her.yaml
task: FetchReach
algorithm: ppo
envs: 16
episodes: 20000
random_episodes: 0
eval_every: 1000
eval_episodes: 50
