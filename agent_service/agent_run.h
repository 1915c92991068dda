// One run of bdrl-agent over LCM: the run folder and its config.yaml, the envs served by
// bdrl-sim, the algorithm and the Trainer, the Bayesian selector of bdrl-uncertainty, the
// heartbeat, the checkpoints, the final evaluation and summary.json. bdrl-agent's main only
// parses the options and calls RunAgent.
#pragma once

#include <string>

#include "agent_service/agent_options.h"
#include "common/config_schema.h"

namespace bdrl::agent {

struct AgentRunOptions {
  std::string resume;  // run folder to continue from its checkpoint ("" = a new run)
  std::string url;     // LCM URL ("" = $LCM_DEFAULT_URL)
  int eval = 0;        // > 0: only this many deterministic episodes, no training
  // At the end, wait up to this long for bdrl-logger to acknowledge every record (re-sending
  // what it lacks); long enough for bdrl-launch to replace a hung logger (30 s).
  double record_drain_s = 60.0;
  // After sim_attempts unanswered attempts, wait this much longer for a bdrl-sim to answer
  // again (SimClientOptions::outage_wait_s); bdrl-launch sets it from its hang timeout and
  // restart delay. 0: stop at once (exit 3).
  double sim_outage_s = 0.0;
};

// Runs `options` (its run_name is set when empty); `schema` is bound to `options` and gives the
// run's config.yaml. At the end, after the records are acknowledged or record_drain_s passed,
// writes the run folder's records.json (the count the logger's files must match). Returns the
// exit code: 0, 1 (no bdrl-sim, or an error), 3 (bdrl-sim stopped answering for longer than
// the attempts and sim_outage_s; the checkpoint is saved). Throws for errors before the training
// starts.
int RunAgent(AgentOptions& options, const ConfigSchema& schema, const AgentRunOptions& run);

}  // namespace bdrl::agent
