// bdrl-logger's and bdrl-dashboard's receive paths: raw bytes on any channel into
// LogRecorder::OnMessage (run filter, records, CSVs, event log) and DashboardModel::Feed, and
// the dashboard's screen laid out from what the model took in, at two terminal sizes.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "fuzz/fuzz_input.h"
#include "logger/dashboard_layout.h"
#include "logger/dashboard_model.h"
#include "logger/log_recorder.h"

namespace {

const char* const kChannels[] = {
    "AGENT_EPISODE",     "AGENT_EVAL",           "AGENT_TRAIN",           "BAYES_TRAIN",
    "HEARTBEAT",         "RENDER_VIDEO",         "AGENT_POLICY_SNAPSHOT", "RECORD_ACK",
    "SIM_STATE",         "BAYES_REQUEST",        "BAYES_UNCERTAINTY",     "AGENT_EPISODE_DATA",
    "SIM_COMMAND_BATCH", "SIM_OBSERVATION_BATCH"};
constexpr size_t kNumChannels = sizeof(kChannels) / sizeof(kChannels[0]);

bdrl::logger::LogRecorder& Recorder() {
  static bdrl::logger::LogRecorder* recorder = [] {
    const std::filesystem::path dir =
        std::filesystem::temp_directory_path() / ("bdrl-fuzz-logger-" + std::to_string(getpid()));
    std::filesystem::remove_all(dir);
    bdrl::logger::LogRecorderOptions o;
    o.run_dir = dir.string();
    o.run_id = "fuzz-run";
    o.log.max_file_bytes = 16 << 20;  // the fuzzer's log stays bounded
    o.log.max_files = 2;
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(
          std::filesystem::temp_directory_path() / ("bdrl-fuzz-logger-" + std::to_string(getpid())),
          ec);
    });
    return new bdrl::logger::LogRecorder(o);
  }();
  return *recorder;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static bdrl::logger::DashboardModel* model = new bdrl::logger::DashboardModel();
  static double now_s = 0.0;
  static int64_t inputs = 0;
  const bdrl::fuzz::FuzzInput in(data, size);
  const std::string channel = kChannels[in.selector % kNumChannels];
  now_s += 0.01;
  Recorder().OnMessage(channel, in.payload, in.payload_size, 1700000000000000, now_s);
  Recorder().Tick(now_s);
  model->Feed(channel, in.payload, in.payload_size, now_s);
  if (++inputs % 16 == 0) {
    for (const auto& line : bdrl::logger::LayoutDashboard(*model, now_s, 80, 24, "fuzz")) {
      bdrl::fuzz::Require(line.text.size() <= 8 * 80, "a screen line stays near its width");
    }
    bdrl::logger::LayoutDashboard(*model, now_s, 120, 40, "fuzz");
  }
  return 0;
}
