# PPO on FetchReach with the dense reward (-distance to the goal, reward_type: dense): the check
# that the PPO implementation learns on an easy signal, beside the sparse configs/ppo_reach.yaml.
# Not a paper setting; the grid never uses it.
include: ppo_reach.yaml
reward_type: dense
