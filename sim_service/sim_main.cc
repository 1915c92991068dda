// bdrl-sim: serves N Fetch env instances over LCM (SIM_COMMAND -> SIM_OBSERVATION,
// SIM_COMMAND_BATCH -> SIM_OBSERVATION_BATCH, SIM_STATE for recorded episodes, HEARTBEAT at
// 1 Hz). A thin shell around SimServer and its SimEndpoint.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <string>

#include "bdrl/heartbeat_t.hpp"
#include "common/clock.h"
#include "common/heartbeat.h"
#include "common/lcm_bus.h"
#include "common/log_streams.h"
#include "common/signals.h"
#include "sim_service/sim_endpoint.h"
#include "sim_service/sim_server.h"

namespace {

int Run(const bdrl::sim::SimServerOptions& options, const std::string& url,
        const std::string& run_id) {
  bdrl::sim::SimServer server(options);
  bdrl::LcmBus bus(url);
  const std::string instance = std::string(bdrl::sim::GetTaskParams(options.task).name) + " envs " +
                               std::to_string(options.id_offset) + "-" +
                               std::to_string(options.id_offset + options.num_envs - 1);
  bdrl::Heartbeat heartbeat("bdrl-sim", instance, run_id);

  const bdrl::sim::SimEndpoint endpoint(server, bus);

  spdlog::info("bdrl-sim: {} on {}", instance, bus.url());
  heartbeat.SetState(bdrl::heartbeat_t::STATE_OK, "serving " + instance);
  int64_t steps_at_beat = 0;
  double beat_time = bdrl::MonotonicSeconds();
  while (!bdrl::StopRequested()) {
    bus.Handle(100);
    const double now = bdrl::MonotonicSeconds();
    if (heartbeat.Due(now)) {
      const double rate = static_cast<double>(server.total_steps() - steps_at_beat) /
                          std::max(now - beat_time, 1e-9);
      heartbeat.Tick(bus, now, server.counters(), rate);
      steps_at_beat = server.total_steps();
      beat_time = now;
    }
  }
  heartbeat.SetState(bdrl::heartbeat_t::STATE_STOPPED, "stopped");
  heartbeat.Tick(bus, bdrl::MonotonicSeconds(), server.counters(), 0.0);
  spdlog::info("bdrl-sim: stopped after {} steps", server.total_steps());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  bdrl::SplitLogStreams();
  CLI::App app{"bdrl-sim: the four sparse-reward Fetch tasks served over LCM"};
  std::string task = "FetchReach";
  std::string url;
  bdrl::sim::SimServerOptions options;
  app.add_option("--task", task, "FetchReach, FetchPush, FetchPickAndPlace or FetchSlide");
  app.add_option("--envs", options.num_envs, "env instances in this process")
      ->check(CLI::Range(1, 1024));
  app.add_option("--id-offset", options.id_offset, "first env id served")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--model-dir", options.model_dir, "directory of the task models");
  app.add_option("--lcm-url", url, "LCM URL (default: $LCM_DEFAULT_URL, then udpm ttl=0)");
  app.add_option("--run-id", options.run_id,
                 "serve only this run's commands (empty: any run); also on the heartbeat");
  CLI11_PARSE(app, argc, argv);

  const auto task_id = bdrl::sim::ParseTask(task);
  if (!task_id) {
    spdlog::error("--task: unknown task '{}'", task);
    return 2;
  }
  options.task = *task_id;
  bdrl::InstallStopHandlers();
  try {
    return Run(options, url, options.run_id);
  } catch (const std::exception& e) {
    spdlog::error("bdrl-sim: {}", e.what());
    return 1;
  }
}
