// bdrl-render: turns recorded episodes (SIM_STATE) into MP4 files under
// <out-dir>/<run_id>/videos/<run_id>__ep<episode>__env<id>.mp4 and announces each on
// RENDER_VIDEO (video_t). A thin shell around EpisodeCollector and EpisodeRenderer.
//
// Threads: the main thread owns LCM (states in, videos and heartbeats out); one worker thread
// renders. The queue between them holds at most --max-queue finished episodes: when full, a
// new episode is dropped whole (counter episodes_dropped), so training is never slowed. The
// worker runs at nice 10 (--nice) and llvmpipe with one raster thread (LP_NUM_THREADS=1 unless
// set), so rendering yields the cores to the training processes.
#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>

#include "bdrl/heartbeat_t.hpp"
#include "bdrl/sim_state_t.hpp"
#include "bdrl/video_t.hpp"
#include "common/clock.h"
#include "common/counters.h"
#include "common/heartbeat.h"
#include "common/lcm_bus.h"
#include "common/signals.h"
#include "sim_service/episode_collector.h"
#include "sim_service/episode_renderer.h"
#include "sim_service/sim_protocol.h"

namespace {

namespace fs = std::filesystem;
using bdrl::sim::kSimStateChannel;
using bdrl::sim::RecordedEpisode;

constexpr const char* kRenderVideoChannel = "RENDER_VIDEO";

struct Options {
  std::string out_dir = "runs";
  int max_queue = 4;
  int nice = 10;  // nice value of the render thread (its GL threads inherit it)
  std::string model_dir = bdrl::sim::DefaultModelDir();
  std::string url;
  std::string run_id;
  bdrl::sim::RenderOptions render;
  bdrl::sim::VideoOptions video;
};

// A run id as a path component: [A-Za-z0-9._-] kept, anything else '_'.
std::string SafeName(const std::string& name) {
  std::string safe = name.empty() ? "unnamed" : name;
  for (char& c : safe) {
    const bool ok = std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-';
    if (!ok) c = '_';
  }
  if (safe == "." || safe == "..") safe = "_";
  return safe;
}

fs::path VideoPath(const fs::path& out_dir, const RecordedEpisode& e) {
  const std::string run = SafeName(e.run_id);
  return fs::absolute(
      out_dir / run / "videos" /
      (run + "__ep" + std::to_string(e.episode) + "__env" + std::to_string(e.env_id) + ".mp4"));
}

// State shared by the LCM thread and the render worker, under one mutex.
class RenderQueue {
 public:
  explicit RenderQueue(size_t capacity) : capacity_(capacity) {
    for (const char* name : {"episodes_rendered", "frames", "episodes_dropped",
                             "incomplete_episodes", "decode_error", "bad_state", "render_error"}) {
      counters_.Register(name);
    }
  }

  // Queues an episode, or drops it (counted) when `capacity` are already waiting.
  void Push(RecordedEpisode episode) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (queue_.size() >= capacity_) {
      counters_.Add("episodes_dropped");
      spdlog::warn("render queue full: dropped run {} episode {} env {}", episode.run_id,
                   episode.episode, episode.env_id);
      return;
    }
    queue_.push_back(std::move(episode));
    wake_.notify_one();
  }

  // Blocks for the next episode; false once Stop() was called (what is queued is dropped).
  bool Pop(RecordedEpisode* episode) {
    std::unique_lock<std::mutex> lock(mutex_);
    wake_.wait(lock, [&] { return stop_ || !queue_.empty(); });
    if (stop_) return false;
    *episode = std::move(queue_.front());
    queue_.pop_front();
    return true;
  }

  void Stop() {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
    counters_.Add("episodes_dropped", static_cast<int64_t>(queue_.size()));
    queue_.clear();
    wake_.notify_all();
  }

  void Finished(bdrl::video_t video) {
    std::lock_guard<std::mutex> lock(mutex_);
    counters_.Add("episodes_rendered");
    counters_.Add("frames", video.num_frames);
    videos_.push_back(std::move(video));
  }

  void Count(const std::string& name, int64_t amount = 1) {
    std::lock_guard<std::mutex> lock(mutex_);
    counters_.Add(name, amount);
  }

  // Hands the finished videos to the LCM thread and copies the counters.
  std::deque<bdrl::video_t> TakeVideos(bdrl::CounterSet* counters) {
    std::lock_guard<std::mutex> lock(mutex_);
    *counters = counters_;
    return std::exchange(videos_, {});
  }

 private:
  const size_t capacity_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<RecordedEpisode> queue_;
  std::deque<bdrl::video_t> videos_;
  bdrl::CounterSet counters_;
  bool stop_ = false;
};

bdrl::video_t RenderOne(bdrl::sim::EpisodeRenderer& renderer, const RecordedEpisode& e,
                        const Options& options) {
  const fs::path path = VideoPath(options.out_dir, e);
  fs::create_directories(path.parent_path());
  const bdrl::sim::EpisodeVideo result =
      renderer.RenderEpisode(e.episode, e.frames, path.string(), options.video);
  bdrl::video_t video;
  video.utime = bdrl::WallMicros();
  video.run_id = e.run_id;
  video.episode = e.episode;
  video.env_id = e.env_id;
  video.path = path.string();
  video.num_frames = result.num_frames;
  video.width = renderer.width();
  video.height = renderer.height();
  video.fps = options.video.fps;
  video.success = result.success;
  video.episode_return = result.episode_return;
  return video;
}

// The worker: one renderer per task, created on first use on this thread.
void RenderLoop(RenderQueue& queue, const Options& options) {
  // Linux: a thread's nice value is per thread; the llvmpipe threads created later inherit it.
  if (options.nice != 0 &&
      setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), options.nice) != 0) {
    spdlog::warn("cannot lower the render thread's priority: {}", std::strerror(errno));
  }
  std::map<bdrl::sim::TaskId, std::unique_ptr<bdrl::sim::EpisodeRenderer>> renderers;
  RecordedEpisode episode;
  while (queue.Pop(&episode)) {
    try {
      auto& renderer = renderers[episode.task];
      if (!renderer) {
        renderer = std::make_unique<bdrl::sim::EpisodeRenderer>(episode.task, options.render,
                                                                options.model_dir);
      }
      bdrl::video_t video = RenderOne(*renderer, episode, options);
      spdlog::info("wrote {} ({} frames)", video.path, video.num_frames);
      queue.Finished(std::move(video));
    } catch (const std::exception& e) {
      queue.Count("render_error");
      spdlog::error("run {} episode {} env {}: {}", episode.run_id, episode.episode, episode.env_id,
                    e.what());
    }
  }
}

int Run(const Options& options) {
  bdrl::LcmBus bus(options.url);
  RenderQueue queue(static_cast<size_t>(options.max_queue));
  bdrl::sim::EpisodeCollector collector;
  bdrl::Heartbeat heartbeat("bdrl-render", "out " + options.out_dir, options.run_id);

  bus.Subscribe<bdrl::sim_state_t>(
      kSimStateChannel,
      [&](const std::string&, const bdrl::sim_state_t& state) {
        const int64_t incomplete = collector.incomplete_episodes();
        const int64_t bad = collector.bad_states();
        std::optional<RecordedEpisode> done = collector.Add(state);
        if (collector.incomplete_episodes() != incomplete) {
          queue.Count("incomplete_episodes", collector.incomplete_episodes() - incomplete);
        }
        if (collector.bad_states() != bad) queue.Count("bad_state");
        if (done) queue.Push(std::move(*done));
      },
      [&](const std::string&, const std::string&) { queue.Count("decode_error"); }, 200);

  std::thread worker(RenderLoop, std::ref(queue), std::cref(options));
  spdlog::info("bdrl-render: {} -> {} on {}", kSimStateChannel, options.out_dir, bus.url());
  heartbeat.SetState(bdrl::heartbeat_t::STATE_OK, "rendering to " + options.out_dir);
  bdrl::CounterSet counters;
  int64_t frames_at_beat = 0;
  double beat_time = bdrl::MonotonicSeconds();
  while (!bdrl::StopRequested()) {
    bus.Handle(100);
    for (const bdrl::video_t& video : queue.TakeVideos(&counters)) {
      bus.Publish(kRenderVideoChannel, video);
    }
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
  queue.Stop();
  worker.join();
  for (const bdrl::video_t& video : queue.TakeVideos(&counters)) {
    bus.Publish(kRenderVideoChannel, video);
  }
  heartbeat.SetState(bdrl::heartbeat_t::STATE_STOPPED, "stopped");
  heartbeat.Tick(bus, bdrl::MonotonicSeconds(), counters, 0.0);
  spdlog::info("bdrl-render: stopped after {} episodes", counters.Get("episodes_rendered"));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bdrl-render: recorded episodes (SIM_STATE) to MP4 files (RENDER_VIDEO)"};
  Options options;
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
  app.add_option("--lcm-url", options.url, "LCM URL (default: $LCM_DEFAULT_URL, then udpm ttl=0)");
  app.add_option("--run-id", options.run_id, "run id reported on the heartbeat");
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
    return Run(options);
  } catch (const std::exception& e) {
    spdlog::error("bdrl-render: {}", e.what());
    return 1;
  }
}
