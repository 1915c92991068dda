// bdrl-render: turns recorded episodes (SIM_STATE) into MP4 files under
// <out-dir>/<run_id>/videos/ (one per episode, named by its kind: video_index.h), indexes each in
// videos/index.csv and announces it on RENDER_VIDEO (video_t). A thin shell around RenderWorker and
// its RenderEndpoint.
// With --from-log <run dir> it reads no LCM traffic: it renders the run's recorded episodes that
// its LCM log holds and videos/index.csv does not (log_replay.h), then exits.
//
// Threads: the main thread owns LCM (states in, videos and heartbeats out); the worker thread
// renders, at nice 10 (--nice) and with llvmpipe's one raster thread (LP_NUM_THREADS=1 unless
// set), so rendering yields the cores to the training processes. Episodes beyond --max-queue
// waiting ones are dropped (render_worker.h).
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "bdrl/heartbeat_t.hpp"
#include "common/clock.h"
#include "common/counters.h"
#include "common/heartbeat.h"
#include "common/lcm_bus.h"
#include "common/log_streams.h"
#include "common/message_tag.h"
#include "common/signals.h"
#include "render_service/log_replay.h"
#include "render_service/render_endpoint.h"
#include "render_service/render_worker.h"
#include "sim_service/sim_protocol.h"

namespace {

int Run(const bdrl::sim::RenderWorkerOptions& options, const std::string& url,
        const std::string& run_id) {
  bdrl::LcmBus bus(url);
  bdrl::sim::RenderWorker worker(options);
  bdrl::Heartbeat heartbeat("bdrl-render", "videos", run_id);
  bdrl::sim::RenderEndpoint endpoint(worker, bus, run_id);

  worker.Start();
  spdlog::info("bdrl-render: {} -> {} on {}", bdrl::sim::kSimStateChannel, options.out_dir,
               bus.url());
  heartbeat.SetState(bdrl::heartbeat_t::STATE_OK, "rendering to " + options.out_dir);
  bdrl::CounterSet counters;
  int64_t frames_at_beat = 0;
  double beat_time = bdrl::MonotonicSeconds();
  while (!bdrl::StopRequested()) {
    bus.Handle(100);
    endpoint.PublishVideos(&counters);
    const double now = bdrl::MonotonicSeconds();
    if (heartbeat.Due(now)) {
      const int64_t frames = counters.Get("frames");
      const double rate =
          static_cast<double>(frames - frames_at_beat) / std::max(now - beat_time, 1e-9);
      heartbeat.Tick(bus, now, counters, rate);
      frames_at_beat = frames;
      beat_time = now;
    }
  }
  worker.Stop();
  endpoint.PublishVideos(&counters);
  heartbeat.SetState(bdrl::heartbeat_t::STATE_STOPPED, "stopped");
  heartbeat.Tick(bus, bdrl::MonotonicSeconds(), counters, 0.0);
  spdlog::info("bdrl-render: stopped after {} episodes", counters.Get("episodes_rendered"));
  return 0;
}

// --from-log: 0 when every missing video was made, 1 otherwise (the log line says why).
// out_dir_given: --out-dir was on the command line; otherwise the run folder's parent.
int FromLog(bdrl::sim::RenderWorkerOptions options, bool out_dir_given,
            std::filesystem::path run_dir, std::string run_id, std::string key_file) {
  run_dir = std::filesystem::absolute(run_dir).lexically_normal();
  if (run_dir.filename().empty()) run_dir = run_dir.parent_path();  // "runs/x/"
  if (run_id.empty()) run_id = run_dir.filename().string();
  spdlog::set_pattern("%v");  // bare lines: bdrl-launch logs them with its own prefix
  if (!out_dir_given) options.out_dir = run_dir.parent_path().string();
  // A tagged run's log holds its messages with their tags: checked with the run's key.
  if (key_file.empty() && std::filesystem::exists(run_dir / "run.key")) {
    key_file = (run_dir / "run.key").string();
  }
  const std::vector<uint8_t> key =
      key_file.empty() ? std::vector<uint8_t>{} : bdrl::ReadKeyFile(key_file);
  options.max_queue = 1 << 20;  // everything missing is rendered, none dropped
  bdrl::sim::RenderWorker worker(options);
  worker.Start();
  const bdrl::sim::LogReplayStats stats =
      bdrl::sim::SubmitMissingVideos(run_dir, run_id, key, worker, options.out_dir);
  worker.Finish();
  bdrl::CounterSet counters;
  const size_t made = worker.TakeVideos(&counters).size();
  spdlog::info(
      "the log of {} holds {} recorded episode(s): {} had videos, {} made again{}; "
      "{} incomplete, {} failed the tag, {} failed validation, {} of another run",
      run_id, stats.episodes, stats.already_indexed, made,
      made == static_cast<size_t>(stats.submitted)
          ? ""
          : " (" + std::to_string(stats.submitted - static_cast<int64_t>(made)) + " failed)",
      stats.incomplete, stats.bad_tag, stats.rejected, stats.foreign_run);
  return made == static_cast<size_t>(stats.submitted) ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  bdrl::SplitLogStreams();
  CLI::App app{"bdrl-render: recorded episodes (SIM_STATE) to MP4 files (RENDER_VIDEO)"};
  bdrl::sim::RenderWorkerOptions options;
  std::string url;
  std::string run_id;
  const CLI::Option* out_dir =
      app.add_option("--out-dir", options.out_dir, "runs folder; videos go to <run_id>/videos/");
  app.add_option("--max-queue", options.max_queue, "finished episodes waiting to render")
      ->check(CLI::Range(1, 1024));
  app.add_option("--nice", options.nice, "nice value of the render thread (0: unchanged)")
      ->check(CLI::Range(0, 19));
  app.add_option("--model-dir", options.model_dir, "directory of the task models");
  app.add_option("--width", options.render.width, "frame width, pixels (even)")
      ->check(CLI::Range(16, 4096));
  app.add_option("--height", options.render.height, "frame height, pixels (even)")
      ->check(CLI::Range(16, 4096));
  app.add_option("--fps", options.video.fps, "video frame rate")->check(CLI::Range(1, 240));
  app.add_flag("!--no-overlay", options.render.overlay, "no text overlay");
  app.add_option("--lcm-url", url, "LCM URL (default: $LCM_DEFAULT_URL, then udpm ttl=0)");
  app.add_option("--run-id", run_id,
                 "render only this run's episodes (empty: any run); also on the heartbeat");
  std::string from_log, key_file;
  app.add_option("--from-log", from_log,
                 "render the recorded episodes of this run folder's LCM log that have no video "
                 "yet, then exit (no LCM)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--key-file", key_file,
                 "with --from-log: the run's key (default: $BDRL_KEY_FILE, then <run>/run.key)");
  CLI11_PARSE(app, argc, argv);
  if (options.render.width % 2 != 0 || options.render.height % 2 != 0) {
    spdlog::error("--width and --height must be even (yuv420p)");
    return 2;
  }
  // llvmpipe starts one raster thread per core by default; the renderer must leave the cores
  // to training, so one unless the user says otherwise.
  setenv("LP_NUM_THREADS", "1", 0);
  bdrl::InstallStopHandlers();
  try {
    if (!from_log.empty()) {
      if (key_file.empty() && std::getenv(bdrl::kKeyFileEnv))
        key_file = std::getenv(bdrl::kKeyFileEnv);
      return FromLog(options, out_dir->count() > 0, from_log, run_id, key_file);
    }
    return Run(options, url, run_id);
  } catch (const std::exception& e) {
    spdlog::error("bdrl-render: {}", e.what());
    return 1;
  }
}
