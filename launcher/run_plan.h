// RunPlan: what one run consists of, with no LCM and no processes. The run's settings come from
// the agent's effective configuration (bdrl-agent ... --print-config), so the config file,
// --task/--algo/--bayes/--seed/--episodes and --set all count exactly as the agent sees them;
// the plan then gives every service the same run id and run folder, and bdrl-uncertainty the
// run's config.yaml (which bdrl-launch writes before starting it).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "launcher/supervisor.h"
#include "render_service/render_options.h"

namespace bdrl::launcher {

// The keys of the effective config the launcher needs.
struct RunSettings {
  std::string task, algorithm, runs_dir = "runs", run_name;
  bool bayes = false, her = false, record = false;
  int64_t seed = 1, episodes = 0;
  int envs = 1, env_id_offset = 0;
  sim::RenderRunOptions render;  // render.*: bdrl-render's --nice and --max-queue
};

// Parses the YAML printed by bdrl-agent --print-config (common's flat config reader); throws
// ConfigError (a std::runtime_error) naming the key of a bad value, or when task or algorithm
// is missing.
RunSettings ParseEffectiveConfig(const std::string& yaml);

struct LaunchOptions {
  std::string build_dir;                // holds sim_service/, agent_service/, ...
  std::vector<std::string> agent_args;  // passed to bdrl-agent unchanged
  std::string lcm_url;                  // "" = the environment's LCM_DEFAULT_URL
  int sims = 1;                         // bdrl-sim processes sharing the envs
  bool render = true, dashboard = false;
  int max_restarts = 3;
  double restart_delay_s = 1.0;
  double hang_timeout_s = 30.0;   // a service without a heartbeat this long is killed, restarted
  std::string cpus = "auto";      // PlaceCpus mode: auto, off or a CPU list for agent and sims
  std::vector<int> allowed_cpus;  // the launcher's own affinity (AllowedCpus())
  bool auth = true;               // tag every message with a per-run key (message_tag.h)
};

// How long the agent waits for a bdrl-sim that stopped answering (its --sim-outage): as long as
// the launcher may take to replace it, the hang timeout (a stopped or hung sim is killed that
// long after its last heartbeat) plus the restart delay plus kSimStartS for the new one to load
// its model and answer.
inline constexpr double kSimStartS = 10.0;
double SimOutageWait(const LaunchOptions& options);

struct RunPlan {
  std::string run_name, run_dir, logs_dir;
  std::vector<ServiceSpec> services;  // start order; awaited heartbeats before the agent
  ServiceSpec agent;
  ServiceSpec dashboard;      // argv empty when off
  std::string cpu_placement;  // what PlaceCpus decided, for the launch log
  std::string key_file;       // <run_dir>/run.key, named to every child; "" with auth off
};

// The services of the run (logger, sims, uncertainty when Bayes is on, render), the agent and
// the dashboard, placed on CPUs by PlaceCpus(options.cpus, ...). bdrl-uncertainty reads its
// settings from <run_dir>/config.yaml (--config); with the agent's --resume DIR it also gets
// --init-from DIR/bayes.bnn. `settings.run_name` must be set; throws std::invalid_argument for
// a bad CPU list. With options.auth every child gets $BDRL_KEY_FILE = plan.key_file (which the
// launcher creates); without, $BDRL_KEY_FILE is set empty, so none inherits a key. The agent gets
// --sim-outage SimOutageWait(options) unless its arguments already hold one.
RunPlan MakeRunPlan(const LaunchOptions& options, const RunSettings& settings);

}  // namespace bdrl::launcher
