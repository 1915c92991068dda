// Hand-built bdrl-sim commands and batches for tests, and raw encoding for malformed ones.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "bdrl/sim_batch_command_t.hpp"
#include "bdrl/sim_command_t.hpp"
#include "support/lcm_encode.h"

namespace bdrl::testing {

inline sim_command_t Command(int8_t code, int env_id, int64_t seq, const std::string& run) {
  sim_command_t c{};
  c.run_id = run;
  c.seq = seq;
  c.env_id = env_id;
  c.command = code;
  c.record = false;
  c.action_dim = 0;
  return c;
}

inline sim_command_t ResetCommand(int env_id, int64_t seq, int64_t seed,
                                  const std::string& run = "run") {
  sim_command_t c = Command(sim_command_t::COMMAND_RESET, env_id, seq, run);
  c.seed = seed;
  return c;
}

inline sim_command_t StepCommand(int env_id, int64_t seq, std::vector<double> action,
                                 const std::string& run = "run") {
  sim_command_t c = Command(sim_command_t::COMMAND_STEP, env_id, seq, run);
  c.action_dim = static_cast<int32_t>(action.size());
  c.action = std::move(action);
  return c;
}

inline sim_batch_command_t BatchCommand(std::vector<sim_command_t> commands,
                                        const std::string& run = "run") {
  sim_batch_command_t b;
  b.run_id = run;
  b.num_commands = static_cast<int32_t>(commands.size());
  b.commands = std::move(commands);
  return b;
}

}  // namespace bdrl::testing
