#include "agent_service/run_schema.h"

namespace bdrl::agent {

ConfigSchema MakeRunSchema(AgentOptions* agent, ServiceOptions* services) {
  ConfigSchema s = MakeAgentSchema(agent);
  uncertainty::AddUncertaintyKeys(&s, &services->uncertainty);
  sim::AddRenderKeys(&s, &services->render);
  return s;
}

void ValidateRunOptions(const AgentOptions& agent, const ServiceOptions& services) {
  ValidateAgentOptions(agent);
  uncertainty::ValidateUncertaintyOptions(services.uncertainty,
                                          agent.trainer.bayes && agent.bayes_lockstep);
  sim::ValidateRenderOptions(services.render);
  const uncertainty::UncertaintyOptions& u = services.uncertainty;
  if (agent.trainer.algorithm == "ppo" && uncertainty::NeedsPolicySnapshots(u)) {
    const std::string key = u.return_target != "mc" ? "return_target" : "action_target";
    throw ConfigError("bad value for key 'uncertainty." + key +
                      "': needs an off-policy algorithm's target critic and actor (not ppo)");
  }
}

void ApplyRunConfig(const FlatConfig& flat, const ConfigSchema& schema, AgentOptions* agent,
                    const ServiceOptions& services) {
  schema.Apply(flat);
  ResolveBayesMechanism(flat, agent);
  ValidateRunOptions(*agent, services);
}

uncertainty::RunKeys RunKeysOf(const AgentOptions& a) {
  uncertainty::RunKeys k;
  k.task = a.task;
  k.runs_dir = a.runs_dir;
  k.run_name = a.run_name;
  k.seed = a.trainer.seed;
  k.bayes = a.trainer.bayes;
  k.her = a.trainer.her;
  k.her_k = a.trainer.her_k;
  k.energy_priority = a.trainer.energy_priority;
  k.checkpoint_every = a.checkpoint_every;
  k.bayes_lockstep = a.bayes_lockstep;
  return k;
}

}  // namespace bdrl::agent
