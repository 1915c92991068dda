# bdrl_goal_reward: the goal reward, its success threshold and the task sizes, header-only with
# no dependencies, so the env library (bdrl_sim_env) shares the definition without the RL core.
# bdrl_rl: the learning core shared by the agent and bdrl-uncertainty (episodes, replay with HER
# and energy prioritisation, normalisers, replay tensors, the action-selector port); no LCM, no
# MuJoCo, no algorithm.
add_library(bdrl_goal_reward INTERFACE)
target_include_directories(bdrl_goal_reward INTERFACE "${CMAKE_SOURCE_DIR}")

add_library(bdrl_rl normalizer.cc replay_buffer.cc replay_tensors.cc)
target_include_directories(bdrl_rl PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(bdrl_rl PUBLIC bdrl_goal_reward bdrl_nn PRIVATE bdrl_warnings)
