#include "render_service/log_replay.h"

#include <spdlog/spdlog.h>

#include <cctype>
#include <map>
#include <optional>
#include <stdexcept>
#include <utility>

#include "bdrl/sim_state_t.hpp"
#include "common/message_tag.h"
#include "lcmtypes/lcm_validate.h"
#include "logger/event_log.h"
#include "sim_service/sim_protocol.h"

namespace bdrl::sim {

namespace fs = std::filesystem;

namespace {

// The file name an indexed video was wanted under: FreeVideoPath's "_<k>" before ".mp4" removed.
std::string WantedName(const std::string& file) {
  const std::string ext = ".mp4";
  if (file.size() <= ext.size() || file.compare(file.size() - ext.size(), ext.size(), ext) != 0) {
    return file;
  }
  const std::string stem = file.substr(0, file.size() - ext.size());
  const size_t cut = stem.rfind('_');
  if (cut == std::string::npos || cut + 1 == stem.size()) return file;
  for (size_t i = cut + 1; i < stem.size(); ++i) {
    if (!std::isdigit(static_cast<unsigned char>(stem[i]))) return file;
  }
  return stem.substr(0, cut) + ext;
}

}  // namespace

LogReplayStats SubmitMissingVideos(const fs::path& run_dir, const std::string& run_id,
                                   const std::vector<uint8_t>& key, RenderWorker& worker,
                                   const fs::path& out_dir) {
  const std::vector<std::string> logs = logger::ListRotatedLogs((run_dir / "log.lcmlog").string());
  if (logs.empty()) throw std::runtime_error("no LCM log " + (run_dir / "log.lcmlog.00").string());
  const fs::path videos = out_dir / SafeName(run_id) / "videos";
  std::map<std::string, int64_t> indexed;  // wanted file name -> rows in index.csv
  const VideoIndex index(videos / "index.csv");
  for (const std::string& file : index.files()) {
    ++indexed[WantedName(file)];
  }
  std::optional<MessageTagger> tagger;
  if (!key.empty()) tagger.emplace(key);
  LogReplayStats stats;
  EpisodeCollector collector;
  std::map<std::string, int64_t> seen;  // wanted file name -> occurrences in the log so far
  sim_state_t state;
  for (const std::string& path : logs) {
    logger::EventLogReader reader(path);
    while (std::optional<logger::LogEvent> event =
               reader.NextOn([](const std::string& c) { return c == kSimStateChannel; })) {
      if (tagger && tagger->Verify(event->channel, event->data.data(), event->data.size()) !=
                        MessageTagger::Verdict::kOk) {
        ++stats.bad_tag;
        continue;
      }
      if (!DecodeLcm(event->data.data(), event->data.size(), &state).ok()) {
        ++stats.rejected;
        continue;
      }
      if (state.run_id != run_id) {
        ++stats.foreign_run;
        continue;
      }
      std::optional<RecordedEpisode> episode = collector.Add(state);
      if (!episode) continue;
      ++stats.episodes;
      const fs::path wanted = VideoPath(out_dir, *episode);
      const std::string name = wanted.filename().string();
      if (++seen[name] <= indexed[name]) {
        ++stats.already_indexed;
        continue;
      }
      // Not indexed: a file under this name is what a killed renderer left half-written.
      std::error_code ec;
      if (indexed[name] == 0 && fs::exists(wanted, ec)) fs::remove(wanted, ec);
      if (worker.Submit(std::move(*episode))) ++stats.submitted;
    }
  }
  stats.incomplete =
      collector.incomplete_episodes() + static_cast<int64_t>(collector.in_progress());
  return stats;
}

}  // namespace bdrl::sim
