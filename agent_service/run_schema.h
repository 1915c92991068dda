// The schema of a whole run's config.yaml: the agent's keys and the other services' sections
// (uncertainty.*, render.*), which bdrl-agent writes and checks for every service of the run.
#pragma once

#include "agent_service/agent_options.h"
#include "common/config_schema.h"
#include "render_service/render_options.h"
#include "uncertainty_service/uncertainty_options.h"

namespace bdrl::agent {

// The settings of the run's other services: the agent only checks them and writes them into
// the run's config.yaml, where bdrl-uncertainty and bdrl-launch read them.
struct ServiceOptions {
  uncertainty::UncertaintyOptions uncertainty;
  sim::RenderRunOptions render;
};

// Every key of a run: the agent's, uncertainty.* and render.*.
ConfigSchema MakeRunSchema(AgentOptions* agent, ServiceOptions* services);
// ValidateAgentOptions, then the uncertainty.* checks with this run's bayes_lockstep and the
// render.* checks.
void ValidateRunOptions(const AgentOptions& agent, const ServiceOptions& services);
// What every entry point does with a run's merged config: the schema's values into `agent` and
// `services` (the schema made by MakeRunSchema on them), bayes_mechanism's presets for the keys
// `flat` does not name, then ValidateRunOptions. @throws ConfigError naming the key.
void ApplyRunConfig(const FlatConfig& flat, const ConfigSchema& schema, AgentOptions* agent,
                    const ServiceOptions& services);
// The run keys bdrl-uncertainty reads back from the run's config.yaml, as this agent has them.
uncertainty::RunKeys RunKeysOf(const AgentOptions& agent);

}  // namespace bdrl::agent
