// bdrl-logger: records every LCM message into runs/<run>/log.lcmlog.NN (a standard LCM event
// log) and the run's CSV metrics, and acknowledges the agent's records on RECORD_ACK; a thin
// shell around LogRecorder. SIGINT/SIGTERM close the files cleanly; a heartbeat carries the
// counters.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <ctime>
#include <string>

#include "bdrl/heartbeat_t.hpp"
#include "common/clock.h"
#include "common/heartbeat.h"
#include "common/lcm_bus.h"
#include "common/log_streams.h"
#include "common/signals.h"
#include "logger/log_recorder.h"

namespace {

constexpr int kQueueCapacity = 10000;  // a logger must not drop bursts (LCM's default is 30)

std::string DefaultRunDir(const std::string& run_id) {
  if (!run_id.empty()) return "runs/" + run_id;
  char stamp[32];
  const std::time_t now = std::time(nullptr);
  std::tm local{};
  localtime_r(&now, &local);
  std::strftime(stamp, sizeof(stamp), "%Y%m%d-%H%M%S", &local);
  return std::string("runs/log-") + stamp;
}

int Run(bdrl::logger::LogRecorderOptions options, const std::string& url,
        const std::string& channels) {
  bdrl::LcmBus bus(url);
  bdrl::logger::LogRecorder recorder(options);
  // Instance: the run folder's name (the full path is in the message).
  const std::string folder = options.run_dir.substr(options.run_dir.find_last_of('/') + 1);
  bdrl::Heartbeat heartbeat("bdrl-logger", folder, options.run_id);
  bus.SubscribeRaw(
      channels,
      [&recorder](const std::string& channel, const void* data, int size) {
        recorder.OnMessage(channel, data, static_cast<size_t>(size), bdrl::WallMicros(),
                           bdrl::MonotonicSeconds());
      },
      kQueueCapacity);
  for (const std::string& note : recorder.startup_notes()) spdlog::info("bdrl-logger: {}", note);
  spdlog::info("bdrl-logger: {} -> {}.NN on {}", channels, recorder.log_base(), bus.url());
  heartbeat.SetState(bdrl::heartbeat_t::STATE_OK, "logging to " + recorder.log().current_path());

  int64_t events_at_beat = 0;
  double beat_time = bdrl::MonotonicSeconds();
  while (!bdrl::StopRequested()) {
    bus.Handle(100);
    const double now = bdrl::MonotonicSeconds();
    recorder.Tick(now);
    if (const auto ack = recorder.TakeAck(bdrl::WallMicros(), now)) {
      bus.Publish(bdrl::logger::kRecordAckChannel, *ack);
    }
    if (!heartbeat.Due(now)) continue;
    heartbeat.SetState(bdrl::heartbeat_t::STATE_OK, "logging to " + recorder.log().current_path());
    const double rate = static_cast<double>(recorder.log().events() - events_at_beat) /
                        std::max(now - beat_time, 1e-9);
    heartbeat.Tick(bus, now, recorder.counters(), rate);
    events_at_beat = recorder.log().events();
    beat_time = now;
  }
  heartbeat.SetState(bdrl::heartbeat_t::STATE_STOPPED, "stopped");
  heartbeat.Tick(bus, bdrl::MonotonicSeconds(), recorder.counters(), 0.0);
  bus.Handle(20);  // log the stopped beat too, when it comes back in time
  recorder.Close(bdrl::MonotonicSeconds());
  spdlog::info("bdrl-logger: stopped after {} events, {} bytes, {} episodes",
               recorder.log().events(), recorder.log().bytes(), recorder.episodes());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  bdrl::SplitLogStreams();
  CLI::App app{"bdrl-logger: LCM event log and CSV metrics of a run"};
  bdrl::logger::LogRecorderOptions options;
  std::string url, channels = ".*";
  double max_file_mb = 256;
  app.add_option("--run-id", options.run_id, "record only this run's messages (default: all)");
  app.add_option("--run-dir", options.run_dir, "run folder (default runs/<run-id>)");
  app.add_option("--channels", channels, "LCM channel regex to record");
  app.add_option("--max-file-mb", max_file_mb, "rotate the log at this size, MB")
      ->check(CLI::Range(0.001, 1e6));
  app.add_option("--max-files", options.log.max_files, "keep at most N log files (0: all)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--lcm-url", url, "LCM URL (default: $LCM_DEFAULT_URL, then udpm ttl=0)");
  CLI11_PARSE(app, argc, argv);

  if (options.run_dir.empty()) options.run_dir = DefaultRunDir(options.run_id);
  while (options.run_dir.size() > 1 && options.run_dir.back() == '/') options.run_dir.pop_back();
  options.log.max_file_bytes = static_cast<int64_t>(max_file_mb * 1024 * 1024);
  bdrl::InstallStopHandlers();
  try {
    return Run(options, url, channels);
  } catch (const std::exception& e) {
    spdlog::error("bdrl-logger: {}", e.what());
    return 1;
  }
}
