// bdrl-launch: starts a whole run (bdrl-logger, bdrl-sim, bdrl-uncertainty when Bayes is on,
// bdrl-render), waits for their heartbeats, then runs bdrl-agent (and bdrl-dashboard in the
// foreground on a terminal); restarts a service that dies, and stops everything when the agent
// ends or on SIGINT/SIGTERM. Unknown options go to bdrl-agent unchanged. A thin shell around
// RunController.
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <stdexcept>

#include "common/log_streams.h"
#include "common/signals.h"
#include "launcher/cpu_placement.h"
#include "launcher/launch_run.h"

int main(int argc, char** argv) {
  bdrl::SplitLogStreams();
  CLI::App app{
      "bdrl-launch: starts a whole run (logger, sims, uncertainty, render, agent, dashboard) "
      "and supervises it. Options it does not know go to bdrl-agent, e.g. --config FILE --task "
      "--algo --bayes --seed --episodes --envs --set key=value"};
  bdrl::launcher::RunControlOptions cli;
  bool no_dashboard = false, force_dashboard = false, no_render = false;
  auto& o = cli.launch;
  o.build_dir = bdrl::launcher::ExeBuildDir();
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
  app.add_option("--restart-delay", o.restart_delay_s, "seconds between a death and a restart")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--hang-timeout", o.hang_timeout_s,
                 "seconds without a heartbeat before a service is killed as hung (0: never)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--heartbeat-timeout", cli.heartbeat_timeout_s,
                 "seconds to wait for the services' first heartbeats")
      ->check(CLI::PositiveNumber);
  app.add_option("--drain-timeout", cli.drain_timeout_s,
                 "seconds bdrl-render may go without finishing one of the last videos")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--progress", cli.progress_s, "seconds between progress lines (no dashboard)")
      ->check(CLI::PositiveNumber);
  app.add_flag("--no-dashboard", no_dashboard, "never start bdrl-dashboard");
  app.add_flag("--dashboard", force_dashboard, "start bdrl-dashboard even without a tty");
  app.add_flag("--no-render", no_render, "no bdrl-render (no videos)");
  bool no_auth = false;
  app.add_flag("--no-auth", no_auth,
               "no message tags: the run's messages are not authenticated (docs/reliability.md)");
  app.add_option("--cpus", o.cpus,
                 "CPUs of the agent and its sims: auto (one sim: the last allowed CPU, the other "
                 "services on the rest), off, or a list such as 1 or 2-3")
      ->capture_default_str();
  app.add_option("--lcm-url", o.lcm_url, "LCM URL for every process (default $LCM_DEFAULT_URL)");
  CLI11_PARSE(app, argc, argv);
  cli.run_tag_set = app.count("--run-tag") > 0;
  o.agent_args = app.remaining();
  o.render = !no_render;
  o.auth = !no_auth;
  o.allowed_cpus = bdrl::launcher::AllowedCpus();
  try {
    bdrl::launcher::PlaceCpus(o.cpus, o.sims, o.allowed_cpus);  // a bad list stops the start here
  } catch (const std::invalid_argument& e) {
    spdlog::error("--cpus: {}", e.what());
    return 2;
  }
  o.dashboard = !no_dashboard && (force_dashboard || isatty(STDOUT_FILENO));
  bdrl::InstallStopHandlers();
  try {
    return bdrl::launcher::RunController(cli).Run();
  } catch (const std::exception& e) {
    spdlog::error("bdrl-launch: {}", e.what());
    return 1;
  }
}
