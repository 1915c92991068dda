// The schema of a whole run's config.yaml: the agent's keys and the uncertainty service's
// uncertainty.* section, which bdrl-agent writes and checks for every service of the run.
#pragma once

#include "agent_service/agent_options.h"
#include "common/config_schema.h"
#include "uncertainty_service/uncertainty_options.h"

namespace bdrl::agent {

// Every key of a run: the agent's and uncertainty.*.
ConfigSchema MakeRunSchema(AgentOptions* agent, uncertainty::UncertaintyOptions* uncertainty);
// ValidateAgentOptions, then the uncertainty.* checks with this run's bayes_lockstep.
void ValidateRunOptions(const AgentOptions& agent, const uncertainty::UncertaintyOptions& u);
// The run keys bdrl-uncertainty reads back from the run's config.yaml, as this agent has them.
uncertainty::RunKeys RunKeysOf(const AgentOptions& agent);

}  // namespace bdrl::agent
