# PickAndPlace with the HER paper's exploration aid (Andrychowicz et al. 2017, Sec. 4.1: "we
# recorded a single state in which the box is grasped and start half of the training episodes
# from this state"): the grid setting plus grasp_start 0.5. Evaluation and test episodes start
# as the task does; grasped training episodes are left out of the training-return conventions
# (summary.json counts them as grasped_episodes). DDPG moves its targets once per 40 updates,
# the setting that learned PickAndPlace best without the aid (docs/results.md).
include: reproduce_fast.yaml
task: FetchPickAndPlace
grasp_start: 0.5
ddpg.target_every: 40
