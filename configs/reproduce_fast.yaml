# The Table II grid at baselines' single-worker update ratio: learning_ebp.yaml with 0.4
# gradient steps per env step (40 batches per 2 x 50 steps), which learns Push as well as one
# step per env step did (SAC 98 % against 92 %, docs/results.md) in a fifth of the updates, so a
# 3000-episode run takes 9-25 minutes on one core instead of 40-75. The targets still move after
# every update: baselines' once-per-cycle move (ddpg.target_every=40) learned Push to only 28 %
# with DDPG (seed 1), against 92 +- 8 % for per-update moves at one update per step.
include: learning_ebp.yaml
updates_per_step: 0.4
