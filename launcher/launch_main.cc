// bdrl-launch: starts a whole run (bdrl-logger, bdrl-sim, bdrl-uncertainty when Bayes is on,
// bdrl-render), waits for their heartbeats, then runs bdrl-agent (and bdrl-dashboard in the
// foreground on a terminal); restarts a service that dies, and stops everything when the agent
// ends or on SIGINT/SIGTERM. Unknown options go to bdrl-agent unchanged.
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "bdrl/heartbeat_t.hpp"
#include "bdrl/sim_state_t.hpp"
#include "common/clock.h"
#include "common/heartbeat.h"
#include "common/lcm_bus.h"
#include "common/run_identity.h"
#include "common/signals.h"
#include "launcher/cpu_placement.h"
#include "launcher/run_plan.h"
#include "launcher/supervisor.h"
#include "sim_service/sim_protocol.h"

namespace {

using bdrl::launcher::DescribeStatus;
using bdrl::launcher::RunPlan;
using bdrl::launcher::Supervisor;
using Kind = bdrl::launcher::SupervisorEvent::Kind;

struct Cli {
  bdrl::launcher::LaunchOptions launch;
  std::string run_name, run_tag, run_dir_file;
  bool run_tag_set = false, print_run_name = false;
  bool no_dashboard = false, force_dashboard = false, no_render = false;
  double heartbeat_timeout_s = 60.0, drain_timeout_s = 60.0, progress_s = 10.0;
};

// The newest beat per (service, pid) of this run.
struct HeartbeatBook {
  std::string run_id;
  std::map<std::pair<std::string, int>, bdrl::heartbeat_t> beats;
  void Add(const bdrl::heartbeat_t& b) {
    if (!b.run_id.empty() && b.run_id != run_id) return;
    beats[{b.service, b.pid}] = b;
  }
  static int64_t Counter(const bdrl::heartbeat_t& b, const std::string& name) {
    for (int i = 0; i < b.num_counters; ++i) {
      if (b.counter_names[static_cast<size_t>(i)] == name) {
        return b.counter_values[static_cast<size_t>(i)];
      }
    }
    return 0;
  }
  const bdrl::heartbeat_t* Find(const std::string& service, int pid) const {
    const auto it = beats.find({service, pid});
    return it == beats.end() ? nullptr : &it->second;
  }
};

std::string ExeBuildDir() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("build") : exe.parent_path().parent_path().string();
}

void Pump(bdrl::LcmBus& bus, Supervisor& sup, const RunPlan& plan, size_t agent, size_t dash,
          int* gave_up) {
  bus.Handle(100);
  for (const auto& e : sup.Poll(bdrl::MonotonicSeconds())) {
    const std::string& name = sup.spec(e.index).name;
    if (e.index == agent || e.index == dash) continue;  // reported by the caller
    if (e.kind == Kind::kHung) {
      spdlog::warn("{} sent no heartbeat for {:.0f} s: killed as hung (see {})", name,
                   sup.spec(e.index).hang_timeout_s, sup.spec(e.index).log_path);
    } else if (e.kind == Kind::kExited) {
      spdlog::warn("{} died ({}); restart {} of {} in {:.0f} s (see {})", name,
                   DescribeStatus(e.status), e.restarts + 1, sup.spec(e.index).max_restarts,
                   sup.spec(e.index).restart_delay_s, sup.spec(e.index).log_path);
    } else if (e.kind == Kind::kRestarted) {
      spdlog::warn("restarted {} (restart {}), pid {}", name, e.restarts, sup.pid(e.index));
    } else {
      spdlog::error("{} died ({}) and has used its {} restarts: stopping the run", name,
                    DescribeStatus(e.status), sup.spec(e.index).max_restarts);
      *gave_up = static_cast<int>(e.index);
    }
  }
  (void)plan;
}

int Launch(Cli& cli) {
  auto& o = cli.launch;
  // 1. The agent's effective configuration decides task, algorithm, seed, Bayes, run folder.
  std::vector<std::string> probe{o.build_dir + "/agent_service/bdrl-agent"};
  probe.insert(probe.end(), o.agent_args.begin(), o.agent_args.end());
  probe.push_back("--print-config");
  std::string yaml;
  const int probe_status = bdrl::launcher::RunCapture(probe, &yaml);
  if (!WIFEXITED(probe_status) || WEXITSTATUS(probe_status) != 0) {
    spdlog::error("bdrl-agent rejected the options ({})", DescribeStatus(probe_status));
    return WIFEXITED(probe_status) ? WEXITSTATUS(probe_status) : 1;
  }
  auto settings = bdrl::launcher::ParseEffectiveConfig(yaml);
  // --run-name, else a name with --run-tag, else the config's run_name (a resumed run keeps
  // its own), else a name tagged with the start time.
  if (!cli.run_name.empty()) {
    settings.run_name = cli.run_name;
  } else if (cli.run_tag_set || settings.run_name.empty()) {
    settings.run_name =
        bdrl::MakeRunName(settings.task, settings.algorithm, settings.bayes, settings.seed,
                          cli.run_tag_set ? cli.run_tag : bdrl::RunStamp(time(nullptr)));
  }
  if (cli.print_run_name) {
    std::printf("%s\n", settings.run_name.c_str());
    return 0;
  }
  const RunPlan plan = bdrl::launcher::MakeRunPlan(o, settings);
  std::filesystem::create_directories(plan.logs_dir);
  if (!cli.run_dir_file.empty()) std::ofstream(cli.run_dir_file) << plan.run_dir << "\n";
  // The run's config.yaml before any service starts: the agent's effective configuration under
  // the run's name (the agent writes the same bytes again), which bdrl-uncertainty reads.
  std::vector<std::string> named(plan.agent.argv);
  named.push_back("--print-config");
  std::string run_yaml;
  const int named_status = bdrl::launcher::RunCapture(named, &run_yaml);
  if (!WIFEXITED(named_status) || WEXITSTATUS(named_status) != 0) {
    spdlog::error("bdrl-agent rejected the options ({})", DescribeStatus(named_status));
    return WIFEXITED(named_status) ? WEXITSTATUS(named_status) : 1;
  }
  bdrl::WriteFileAtomically(plan.run_dir + "/config.yaml", run_yaml);

  auto console = std::make_shared<spdlog::sinks::stderr_sink_mt>();
  auto file = std::make_shared<spdlog::sinks::basic_file_sink_mt>(plan.logs_dir + "/launch.log");
  auto logger = std::make_shared<spdlog::logger>("launch", spdlog::sinks_init_list{console, file});
  logger->set_pattern("[%H:%M:%S] [launch] %^%l%$ %v");
  logger->flush_on(spdlog::level::info);
  spdlog::set_default_logger(logger);
  spdlog::info("run {} in {} ({} {} on {}, Bayes {}, {} episodes)", plan.run_name, plan.run_dir,
               settings.algorithm, settings.her ? "+ HER" : "", settings.task,
               settings.bayes ? "on" : "off", settings.episodes);
  spdlog::info("{}", plan.cpu_placement);

  bdrl::LcmBus bus(o.lcm_url);
  Supervisor sup;
  HeartbeatBook book{plan.run_name, {}};
  bus.Subscribe<bdrl::heartbeat_t>(
      bdrl::kHeartbeatChannel,
      [&](const std::string&, const bdrl::heartbeat_t& b) {
        book.Add(b);
        sup.MarkAlive(static_cast<pid_t>(b.pid), bdrl::MonotonicSeconds());  // our children only
      },
      nullptr, 200);
  int64_t recorded = 0;  // recorded episodes finished by the sims, for the render drain
  bus.Subscribe<bdrl::sim_state_t>(
      bdrl::sim::kSimStateChannel,
      [&](const std::string&, const bdrl::sim_state_t& st) {
        if (st.last && st.run_id == plan.run_name) ++recorded;
      },
      nullptr, 200);

  for (const auto& spec : plan.services) sup.Add(spec);
  const size_t agent = sup.Add(plan.agent);
  const size_t dash = plan.dashboard.argv.empty() ? SIZE_MAX : sup.Add(plan.dashboard);
  int gave_up = -1;

  // 2. The services, then their heartbeats (each from the pid the launcher started).
  for (size_t i = 0; i < plan.services.size(); ++i) {
    sup.Start(i);
    spdlog::info("started {} (pid {}), log {}", sup.spec(i).name, sup.pid(i), sup.spec(i).log_path);
  }
  const double deadline = bdrl::MonotonicSeconds() + cli.heartbeat_timeout_s;
  std::set<size_t> waiting;
  for (size_t i = 0; i < plan.services.size(); ++i) waiting.insert(i);
  while (!waiting.empty() && !bdrl::StopRequested() && gave_up < 0) {
    if (bdrl::MonotonicSeconds() > deadline) {
      for (size_t i : waiting)
        spdlog::error("no heartbeat from {} within {:.0f} s (see {})", sup.spec(i).name,
                      cli.heartbeat_timeout_s, sup.spec(i).log_path);
      sup.StopAll();
      return 1;
    }
    Pump(bus, sup, plan, agent, dash, &gave_up);
    for (auto it = waiting.begin(); it != waiting.end();) {
      const auto& spec = sup.spec(*it);
      const bool up = sup.running(*it) && book.Find(spec.heartbeat_service, sup.pid(*it));
      it = up ? waiting.erase(it) : std::next(it);
    }
  }
  int rc = 0;
  if (!bdrl::StopRequested() && gave_up < 0) {
    spdlog::info("all services beating; starting bdrl-agent (log {})", plan.agent.log_path);
    sup.Start(agent);
    if (dash != SIZE_MAX) {
      console->set_level(spdlog::level::off);  // the dashboard owns the terminal
      sup.Start(dash);
    }
    double next_progress = bdrl::MonotonicSeconds() + cli.progress_s;
    while (!bdrl::StopRequested() && gave_up < 0 && sup.running(agent)) {
      Pump(bus, sup, plan, agent, dash, &gave_up);
      if (dash != SIZE_MAX && !sup.running(dash) && console->level() == spdlog::level::off) {
        console->set_level(spdlog::level::info);
        spdlog::info("dashboard closed; the run goes on (Ctrl-C stops it)");
      }
      const double now = bdrl::MonotonicSeconds();
      if (now >= next_progress && console->level() != spdlog::level::off) {
        next_progress = now + cli.progress_s;
        const auto* b = book.Find("bdrl-agent", sup.pid(agent));
        spdlog::info("bdrl-agent: {} of {} episodes", b ? b->message : "starting",
                     settings.episodes);
      }
    }
    if (!sup.running(agent) && !bdrl::StopRequested()) {
      const int status = sup.last_status(agent);
      rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      (rc == 0 ? spdlog::info("bdrl-agent finished ({})", DescribeStatus(status))
               : spdlog::error("bdrl-agent failed ({}), see {}", DescribeStatus(status),
                               plan.agent.log_path));
    }
  }
  if (bdrl::StopRequested()) {
    spdlog::info("signal {}: stopping the run", bdrl::StopSignal());
    rc = 128 + bdrl::StopSignal();
  } else if (gave_up >= 0) {
    rc = 1;
  }
  if (dash != SIZE_MAX) sup.Stop(dash);
  console->set_level(spdlog::level::info);
  if (sup.running(agent)) sup.Stop(agent);
  // 3. Let bdrl-render finish the queued videos (it drops its queue when stopped).
  const size_t render = plan.services.size() - 1;
  if (o.render && rc == 0 && settings.record && sup.running(render)) {
    const double until = bdrl::MonotonicSeconds() + cli.drain_timeout_s;
    int64_t done = -1;
    while (bdrl::MonotonicSeconds() < until && !bdrl::StopRequested()) {
      Pump(bus, sup, plan, agent, dash, &gave_up);
      const auto* b = book.Find("bdrl-render", sup.pid(render));
      if (b == nullptr) continue;
      done = HeartbeatBook::Counter(*b, "episodes_rendered") +
             HeartbeatBook::Counter(*b, "episodes_dropped") +
             HeartbeatBook::Counter(*b, "render_error");
      if (done >= recorded) break;
    }
    spdlog::info("bdrl-render: {} of {} recorded episodes done", done, recorded);
  }
  for (const auto& name : sup.StopAll()) spdlog::info("stopped {}", name);
  const bool summary = std::filesystem::exists(plan.run_dir + "/summary.json");
  spdlog::info("run folder {}: {}", plan.run_dir,
               summary ? "complete (summary.json written)" : "no summary.json (run not finished)");
  std::printf("run_dir=%s\n", plan.run_dir.c_str());
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "bdrl-launch: starts a whole run (logger, sims, uncertainty, render, agent, dashboard) "
      "and supervises it. Options it does not know go to bdrl-agent, e.g. --config FILE --task "
      "--algo --bayes --seed --episodes --envs --set key=value"};
  Cli cli;
  auto& o = cli.launch;
  o.build_dir = ExeBuildDir();
  app.allow_extras();
  app.add_option("--build-dir", o.build_dir, "folder holding the bdrl-* programs")
      ->capture_default_str();
  app.add_option("--run-name", cli.run_name,
                 "run name (default task__algo[_bayes]__seed__<UTC start time>)");
  app.add_option("--run-tag", cli.run_tag,
                 "last field of the run name instead of the start time (\"\": none)");
  app.add_flag("--print-run-name", cli.print_run_name, "print the run's name and exit");
  app.add_option("--run-dir-file", cli.run_dir_file, "write the run folder's path to this file");
  app.add_option("--sims", o.sims, "bdrl-sim processes sharing the envs")->check(CLI::Range(1, 64));
  app.add_option("--max-restarts", o.max_restarts, "restarts per service over the run")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--restart-delay", o.restart_delay_s, "seconds between a death and a restart");
  app.add_option("--hang-timeout", o.hang_timeout_s,
                 "seconds without a heartbeat before a service is killed as hung (0: never)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--heartbeat-timeout", cli.heartbeat_timeout_s,
                 "seconds to wait for the services' first heartbeats");
  app.add_option("--drain-timeout", cli.drain_timeout_s,
                 "seconds bdrl-render may take for the last videos");
  app.add_option("--progress", cli.progress_s, "seconds between progress lines (no dashboard)");
  app.add_flag("--no-dashboard", cli.no_dashboard, "never start bdrl-dashboard");
  app.add_flag("--dashboard", cli.force_dashboard, "start bdrl-dashboard even without a tty");
  app.add_flag("--no-render", cli.no_render, "no bdrl-render (no videos)");
  app.add_option("--cpus", o.cpus,
                 "CPUs of the agent and its sims: auto (one sim: the last allowed CPU, the other "
                 "services on the rest), off, or a list such as 1 or 2-3")
      ->capture_default_str();
  app.add_option("--lcm-url", o.lcm_url, "LCM URL for every process (default $LCM_DEFAULT_URL)");
  CLI11_PARSE(app, argc, argv);
  cli.run_tag_set = app.count("--run-tag") > 0;
  o.agent_args = app.remaining();
  o.render = !cli.no_render;
  o.allowed_cpus = bdrl::launcher::AllowedCpus();
  o.dashboard = !cli.no_dashboard && (cli.force_dashboard || isatty(STDOUT_FILENO));
  bdrl::InstallStopHandlers();
  try {
    return Launch(cli);
  } catch (const std::exception& e) {
    spdlog::error("bdrl-launch: {}", e.what());
    return 1;
  }
}
