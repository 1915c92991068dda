// RenderWorker: bdrl-render's render thread and the state it shares with the LCM thread. No LCM.
//
// Finished episodes wait in a WorkQueue of at most max_queue episodes: when it is full, a new
// episode is dropped whole (counter episodes_dropped), so training is never slowed. The thread
// runs at nice `nice` and keeps one EpisodeRenderer per task, created on first use. Each video
// goes to <out_dir>/<run_id>/videos/<VideoFileName> (never over an existing file:
// FreeVideoPath), gets its row in videos/index.csv, and is handed back as a video_t by
// TakeVideos. Stop() drops what is still queued (counted) and joins the thread.
#pragma once

#include <cstdint>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "bdrl/video_t.hpp"
#include "common/counters.h"
#include "common/work_queue.h"
#include "render_service/episode_collector.h"
#include "render_service/episode_renderer.h"
#include "render_service/video_index.h"
#include "render_service/video_writer.h"
#include "sim_service/fetch_env.h"

namespace bdrl::sim {

struct RenderWorkerOptions {
  std::string out_dir = "runs";
  int max_queue = 4;
  int nice = 10;  // nice value of the render thread (its GL threads inherit it); 0: unchanged
  std::string model_dir = DefaultModelDir();
  RenderOptions render;
  VideoOptions video;
};

// A run id as a path component: [A-Za-z0-9._-] kept, anything else '_'.
std::string SafeName(const std::string& name);

// Where the video of episode `e` goes (absolute), before FreeVideoPath.
std::filesystem::path VideoPath(const std::filesystem::path& out_dir, const RecordedEpisode& e);

class RenderWorker {
 public:
  explicit RenderWorker(const RenderWorkerOptions& options);
  ~RenderWorker();  // Stop()
  RenderWorker(const RenderWorker&) = delete;
  RenderWorker& operator=(const RenderWorker&) = delete;

  // Starts the render thread (once); queued episodes are rendered from then on.
  void Start();
  // Queues a finished episode; false when the queue is full or stopped (counted, logged).
  bool Submit(RecordedEpisode episode);
  // Adds to one of the counters (the LCM side's incomplete_episodes, bad_state, decode_error).
  void Count(const std::string& name, int64_t amount = 1);
  // Drops the queued episodes (counted), lets the one being rendered finish, joins the thread.
  void Stop();
  // Refuses further episodes, renders every queued one, joins the thread.
  void Finish();

  // Hands over the videos finished since the last call and copies the counters into *counters:
  // episodes_rendered, frames, episodes_dropped, incomplete_episodes, decode_error, bad_state,
  // render_error.
  std::deque<video_t> TakeVideos(CounterSet* counters);

 private:
  void Loop();
  video_t RenderOne(EpisodeRenderer& renderer, const RecordedEpisode& e);

  const RenderWorkerOptions options_;
  WorkQueue<RecordedEpisode> queue_;
  std::mutex mutex_;  // guards videos_ and counters_
  std::deque<video_t> videos_;
  CounterSet counters_;
  std::thread thread_;
  // Render thread only: one index per videos folder, loaded on first use.
  std::map<std::filesystem::path, std::unique_ptr<VideoIndex>> indexes_;
};

}  // namespace bdrl::sim
