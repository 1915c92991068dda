// Sizes of the Fetch tasks as the learners see them: observation, goal and action lengths and
// the episode length. The agent and bdrl-uncertainty size their networks and replays from this
// one table; it matches FetchEnv (sim_service/fetch_env.h), which the tests check.
#pragma once

#include <string_view>

namespace bdrl::rl {

struct TaskDims {
  std::string_view name;  // "FetchReach", ...
  int obs_dim;
  int goal_dim;
  int action_dim;
  int max_steps;  // episodes are truncated here, never terminated

  // The network input [observation, desired goal].
  constexpr int state_dim() const { return obs_dim + goal_dim; }
};

// clang-format off
inline constexpr TaskDims kFetchTaskDims[] = {
    // name,              obs, goal, action, steps
    {"FetchReach",          10,  3,    4,      50},
    {"FetchPush",           25,  3,    4,      50},
    {"FetchPickAndPlace",   25,  3,    4,      50},
    {"FetchSlide",          25,  3,    4,      50},
};
// clang-format on

// The entry named exactly `name`, or nullptr.
constexpr const TaskDims* FindTaskDims(std::string_view name) {
  for (const TaskDims& t : kFetchTaskDims) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

}  // namespace bdrl::rl
