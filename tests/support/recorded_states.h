// The SIM_STATE messages bdrl-sim sends for one recorded FetchReach episode at rest (env 1,
// seed 5): steps 0..last_step, the arm where Reset put it, reward -1 per step. With
// complete = false the final state is not marked last, as when the sender died mid-episode.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bdrl/sim_state_t.hpp"
#include "sim_service/fetch_env.h"

namespace bdrl::testing {

inline std::vector<sim_state_t> RecordedReachStates(const std::string& run, int64_t episode,
                                                    int last_step, bool complete = true) {
  sim::FetchEnv env(sim::TaskId::kReach);
  env.Reset(5);
  std::vector<sim_state_t> states;
  for (int t = 0; t <= last_step; ++t) {
    sim_state_t s{};
    s.run_id = run;
    s.env_id = 1;
    s.episode = episode;
    s.seed = 5;
    s.task = "FetchReach";
    s.step = t;
    s.last = complete && t == last_step;
    s.nq = env.nq();
    s.qpos.resize(static_cast<size_t>(env.nq()));
    env.GetQpos(s.qpos.data());
    for (int k = 0; k < 3; ++k) s.desired_goal[k] = env.desired_goal()[static_cast<size_t>(k)];
    s.reward = t == 0 ? 0.0 : -1.0;
    s.success = false;
    states.push_back(s);
  }
  return states;
}

}  // namespace bdrl::testing
