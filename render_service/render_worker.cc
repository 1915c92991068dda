#include "render_service/render_worker.h"

#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstring>
#include <exception>
#include <map>
#include <memory>
#include <optional>
#include <utility>

#include "common/clock.h"

namespace bdrl::sim {

namespace fs = std::filesystem;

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
  return fs::absolute(out_dir / run / "videos" / VideoFileName(IdentityOf(e)));
}

RenderWorker::RenderWorker(const RenderWorkerOptions& options)
    : options_(options), queue_(static_cast<size_t>(options.max_queue)) {
  for (const char* name : {"episodes_rendered", "frames", "episodes_dropped", "incomplete_episodes",
                           "decode_error", "bad_state", "render_error"}) {
    counters_.Register(name);
  }
}

RenderWorker::~RenderWorker() { Stop(); }

void RenderWorker::Start() {
  if (!thread_.joinable() && !queue_.closed()) thread_ = std::thread([this] { Loop(); });
}

bool RenderWorker::Submit(RecordedEpisode episode) {
  if (queue_.Push(std::move(episode))) return true;
  // A refused episode is left untouched by Push.
  spdlog::warn("render queue full: dropped run {} episode {} env {}", episode.run_id,
               episode.episode, episode.env_id);
  return false;
}

void RenderWorker::Count(const std::string& name, int64_t amount) {
  std::lock_guard<std::mutex> lock(mutex_);
  counters_.Add(name, amount);
}

void RenderWorker::Stop() {
  queue_.CloseAndDiscard();
  if (thread_.joinable()) thread_.join();
}

void RenderWorker::Finish() {
  queue_.Close();
  if (thread_.joinable()) thread_.join();
}

std::deque<video_t> RenderWorker::TakeVideos(CounterSet* counters) {
  std::lock_guard<std::mutex> lock(mutex_);
  *counters = counters_;
  counters->Add("episodes_dropped", queue_.dropped());
  return std::exchange(videos_, {});
}

video_t RenderWorker::RenderOne(EpisodeRenderer& renderer, const RecordedEpisode& e) {
  const fs::path wanted = VideoPath(options_.out_dir, e);
  fs::create_directories(wanted.parent_path());
  std::unique_ptr<VideoIndex>& index = indexes_[wanted.parent_path()];
  if (!index) index = std::make_unique<VideoIndex>(wanted.parent_path() / "index.csv");
  const fs::path path = FreeVideoPath(wanted, index->files());
  EpisodeLabel label;
  label.episode = e.episode;
  label.evaluation = e.evaluation;
  label.eval_episode = e.eval_episode;
  label.algorithm = e.algorithm;
  label.bayes = e.bayes;
  const EpisodeVideo result =
      renderer.RenderEpisode(label, e.frames, path.string(), options_.video);
  index->Append(MakeIndexRow(path.filename().string(), e, result.num_frames, result.success,
                             result.episode_return));
  video_t video;
  video.utime = WallMicros();
  video.run_id = e.run_id;
  video.episode = e.episode;
  video.env_id = e.env_id;
  video.path = path.string();
  video.num_frames = result.num_frames;
  video.width = renderer.width();
  video.height = renderer.height();
  video.fps = options_.video.fps;
  video.success = result.success;
  video.episode_return = result.episode_return;
  return video;
}

void RenderWorker::Loop() {
  // Linux: a thread's nice value is per thread; the llvmpipe threads created later inherit it.
  if (options_.nice != 0 &&
      setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), options_.nice) != 0) {
    spdlog::warn("cannot lower the render thread's priority: {}", std::strerror(errno));
  }
  // Created, used and destroyed on this thread: an OSMesa context belongs to one thread.
  std::map<TaskId, std::unique_ptr<EpisodeRenderer>> renderers;
  while (std::optional<RecordedEpisode> episode = queue_.Pop()) {
    try {
      auto& renderer = renderers[episode->task];
      if (!renderer) {
        renderer =
            std::make_unique<EpisodeRenderer>(episode->task, options_.render, options_.model_dir);
      }
      video_t video = RenderOne(*renderer, *episode);
      spdlog::info("wrote {} ({} frames)", video.path, video.num_frames);
      std::lock_guard<std::mutex> lock(mutex_);
      counters_.Add("episodes_rendered");
      counters_.Add("frames", video.num_frames);
      videos_.push_back(std::move(video));
    } catch (const std::exception& e) {
      Count("render_error");
      spdlog::error("run {} episode {} env {}: {}", episode->run_id, episode->episode,
                    episode->env_id, e.what());
    }
  }
}

}  // namespace bdrl::sim
