#include "launcher/run_plan.h"

#include "launcher/cpu_placement.h"

#include <algorithm>
#include <cstdio>
#include <stdexcept>

#include "common/config_schema.h"
#include "common/message_tag.h"

namespace bdrl::launcher {
namespace {

std::string Bin(const LaunchOptions& o, const std::string& rel) { return o.build_dir + "/" + rel; }

// The run folder of the agent's --resume (CLI11 takes "--resume DIR" and "--resume=DIR").
std::string ResumeDir(const std::vector<std::string>& agent_args) {
  for (size_t i = 0; i < agent_args.size(); ++i) {
    const std::string& a = agent_args[i];
    if (a == "--resume" && i + 1 < agent_args.size()) return agent_args[i + 1];
    if (a.rfind("--resume=", 0) == 0) return a.substr(9);
  }
  return "";
}

bool HasOption(const std::vector<std::string>& args, const std::string& flag) {
  for (const auto& a : args) {
    if (a == flag || a.rfind(flag + "=", 0) == 0) return true;
  }
  return false;
}

}  // namespace

double SimOutageWait(const LaunchOptions& o) {
  return o.hang_timeout_s + o.restart_delay_s + kSimStartS;
}

RunSettings ParseEffectiveConfig(const std::string& yaml) {
  const FlatConfig flat = ParseConfigText(yaml, "effective config");
  if (flat.count("task") == 0 || flat.count("algorithm") == 0) {
    throw ConfigError("effective config lacks task or algorithm");
  }
  RunSettings s;
  int record_every = 0;
  bool record_eval = false;
  ConfigSchema schema;
  schema.Add("task", &s.task, "");
  schema.Add("algorithm", &s.algorithm, "");
  schema.Add("runs_dir", &s.runs_dir, "");
  schema.Add("run_name", &s.run_name, "");
  schema.Add("bayes", &s.bayes, "");
  schema.Add("her", &s.her, "");
  schema.Add("seed", &s.seed, "");
  schema.Add("episodes", &s.episodes, "");
  schema.Add("envs", &s.envs, "");
  schema.Add("env_id_offset", &s.env_id_offset, "");
  schema.Add("record_every", &record_every, "");
  schema.Add("record_eval", &record_eval, "");
  sim::AddRenderKeys(&schema, &s.render);
  // The agent has checked every key; the launcher reads its own and render.*.
  schema.ApplyOwn(flat, "render.");
  sim::ValidateRenderOptions(s.render);
  s.record = record_every > 0 || record_eval;
  if (s.runs_dir.empty()) s.runs_dir = ".";
  return s;
}

RunPlan MakeRunPlan(const LaunchOptions& o, const RunSettings& s) {
  if (s.run_name.empty()) throw std::invalid_argument("MakeRunPlan: run name not set");
  RunPlan plan;
  plan.run_name = s.run_name;
  plan.run_dir = s.runs_dir + "/" + s.run_name;
  plan.logs_dir = plan.run_dir + "/logs";
  std::vector<std::pair<std::string, std::string>> env;
  if (!o.lcm_url.empty()) env.emplace_back("LCM_DEFAULT_URL", o.lcm_url);
  if (o.auth) plan.key_file = plan.run_dir + "/run.key";
  env.emplace_back(kKeyFileEnv, plan.key_file);
  const std::string& id = s.run_name;
  const int sims = std::max(1, std::min(o.sims, s.envs));
  const CpuPlacement cpus = PlaceCpus(o.cpus, sims, o.allowed_cpus);
  plan.cpu_placement = cpus.reason;
  // Every service off the lockstep gets cpus.others; the sims and the agent cpus.lockstep.
  auto service = [&](const std::string& name, const std::string& hb,
                     std::vector<std::string> argv) {
    ServiceSpec spec;
    spec.cpus = cpus.others;
    spec.name = name;
    spec.heartbeat_service = hb;
    spec.argv = std::move(argv);
    spec.log_path = plan.logs_dir + "/" + name + ".log";
    spec.env = env;
    spec.max_restarts = o.max_restarts;
    spec.restart_delay_s = o.restart_delay_s;
    spec.hang_timeout_s = hb.empty() ? 0.0 : o.hang_timeout_s;
    return spec;
  };
  plan.services.push_back(
      service("bdrl-logger", "bdrl-logger",
              {Bin(o, "logger/bdrl-logger"), "--run-id", id, "--run-dir", plan.run_dir}));
  for (int k = 0; k < sims; ++k) {
    const int first = s.env_id_offset + k * s.envs / sims;
    const int count = s.env_id_offset + (k + 1) * s.envs / sims - first;
    plan.services.push_back(
        service("bdrl-sim#" + std::to_string(k), "bdrl-sim",
                {Bin(o, "sim_service/bdrl-sim"), "--task", s.task, "--envs", std::to_string(count),
                 "--id-offset", std::to_string(first), "--run-id", id}));
    plan.services.back().cpus = cpus.lockstep;
  }
  if (s.bayes) {
    // Every setting but the run's files and CPUs comes from the run's config.yaml, as the
    // agent sees it (task, seed, HER, EBP, checkpoint_every, bayes_lockstep, uncertainty.*).
    plan.services.push_back(service(
        "bdrl-uncertainty", "bdrl-uncertainty",
        {Bin(o, "uncertainty_service/bdrl-uncertainty"), "--config", plan.run_dir + "/config.yaml",
         "--run-id", id, "--checkpoint", plan.run_dir + "/bayes.bnn"}));
    // A resumed or evaluated run starts from the trained B_phi of the run it continues.
    if (const std::string resumed = ResumeDir(o.agent_args); !resumed.empty()) {
      plan.services.back().argv.insert(plan.services.back().argv.end(),
                                       {"--init-from", resumed + "/bayes.bnn"});
    }
    // Replies on the agent's CPU (it waits for them: no idle core to wake), updates elsewhere.
    if (!cpus.lockstep.empty() && !cpus.others.empty()) {
      ServiceSpec& u = plan.services.back();
      u.argv.insert(u.argv.end(), {"--serve-cpus", FormatCpuList(cpus.lockstep), "--train-cpus",
                                   FormatCpuList(cpus.others)});
      u.cpus = cpus.others;
      u.cpus.insert(u.cpus.end(), cpus.lockstep.begin(), cpus.lockstep.end());
      std::sort(u.cpus.begin(), u.cpus.end());
    }
  }
  if (o.render) {
    plan.services.push_back(service(
        "bdrl-render", "bdrl-render",
        {Bin(o, "render_service/bdrl-render"), "--out-dir", s.runs_dir, "--run-id", id, "--nice",
         std::to_string(s.render.nice), "--max-queue", std::to_string(s.render.max_queue)}));
  }
  // The agent beats from a thread of its own, so a silent agent is a stopped or wedged one:
  // killed as hung like the services (not restarted; the run resumes from its checkpoint).
  plan.agent = service("bdrl-agent", "bdrl-agent", {Bin(o, "agent_service/bdrl-agent")});
  for (const auto& a : o.agent_args) plan.agent.argv.push_back(a);
  if (!HasOption(o.agent_args, "--sim-outage")) {
    char wait[32];
    std::snprintf(wait, sizeof wait, "%.1f", SimOutageWait(o));
    plan.agent.argv.insert(plan.agent.argv.end(), {"--sim-outage", wait});
  }
  plan.agent.argv.insert(plan.agent.argv.end(), {"--set", "run_name=" + id});
  plan.agent.restart = false;
  plan.agent.cpus = cpus.lockstep;
  plan.agent.stop_timeout_s = 60.0;  // it saves a checkpoint on the way out
  if (o.dashboard) {
    plan.dashboard = service("bdrl-dashboard", "",
                             {Bin(o, "logger/bdrl-dashboard"), "--run-id", id, "--target-episodes",
                              std::to_string(s.episodes)});
    plan.dashboard.log_path.clear();  // the terminal
    plan.dashboard.own_process_group = false;
    plan.dashboard.restart = false;
    plan.dashboard.stop_timeout_s = 5.0;
  }
  return plan;
}

}  // namespace bdrl::launcher
