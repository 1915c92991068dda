# The Table II grid at baselines' single-worker update ratio: learning_ebp.yaml with 0.4
# gradient steps per env step (40 batches per 2 x 50 steps), which learns Push as well as one
# step per env step did (SAC 98 % against 92 %, docs/results.md) in a fifth of the updates, so a
# 3000-episode run takes 9-15 minutes on one core instead of 40-75.
include: learning_ebp.yaml
updates_per_step: 0.4
ddpg:
  # baselines' DDPG+HER moves its targets once per cycle of 40 batches: with 0.4 updates per
  # step that is its single-worker schedule exactly (PickAndPlace 32 % over 300 test episodes
  # against 23.7 % at one update per step with per-update targets, seed 1).
  target_every: 40
