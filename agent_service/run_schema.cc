#include "agent_service/run_schema.h"

namespace bdrl::agent {

ConfigSchema MakeRunSchema(AgentOptions* agent, uncertainty::UncertaintyOptions* uncertainty) {
  ConfigSchema s = MakeAgentSchema(agent);
  uncertainty::AddUncertaintyKeys(&s, uncertainty);
  return s;
}

void ValidateRunOptions(const AgentOptions& agent, const uncertainty::UncertaintyOptions& u) {
  ValidateAgentOptions(agent);
  uncertainty::ValidateUncertaintyOptions(u, agent.trainer.bayes && agent.bayes_lockstep);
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
