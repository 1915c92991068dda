// Video names and videos/index.csv. Every recorded episode ends as its own file whose name says
// its kind (VideoFileName), a file that exists is never replaced (FreeVideoPath), and each
// finished video gets one row in <run>/videos/index.csv (VideoIndex). No LCM, no GL.
#pragma once

#include <cstdint>
#include <filesystem>
#include <set>
#include <string>

#include "render_service/episode_collector.h"

namespace bdrl::sim {

// What tells one recorded episode of a run from another (sim_state_t's labels).
struct VideoIdentity {
  int32_t evaluation = 0;    // 0: training; k >= 1: the run's k-th evaluation
  int32_t eval_episode = 0;  // episode within the evaluation
  int64_t episode = 0;       // training episode count when the episode started
  int32_t env_id = 0;
};

VideoIdentity IdentityOf(const RecordedEpisode& e);

// train_ep000100_env0.mp4 or eval003_after000200_ep04_env1.mp4: numbers are zero-padded to a
// minimum width and separated by letters, so distinct identities give distinct names.
std::string VideoFileName(const VideoIdentity& id);

// `wanted` if neither it exists nor `taken` holds its file name, else the first free
// <stem>_2.mp4, <stem>_3.mp4, ...: a resumed run that redoes an episode never replaces a video.
std::filesystem::path FreeVideoPath(const std::filesystem::path& wanted,
                                    const std::set<std::string>& taken);

// One row of index.csv.
struct VideoIndexRow {
  std::string file;  // file name inside videos/
  VideoIdentity id;
  bool success = false;
  double episode_return = 0.0;
  int frames = 0;
  double mean_u_model = 0.0, mean_u_aleatoric = 0.0, mean_u_reward = 0.0;  // over steps 1..N
  double bayes_share = 0.0;  // share of steps 1..N that executed the Bayesian action
};

// The row of a rendered episode (file name, identity, means over its steps).
VideoIndexRow MakeIndexRow(const std::string& file, const RecordedEpisode& e, int frames,
                           bool success, double episode_return);

inline constexpr const char* kVideoIndexHeader =
    "file,kind,episode,evaluation,eval_episode,env,success,return,frames,mean_u_model,"
    "mean_u_aleatoric,mean_u_reward,bayes_share";

// Appends rows to one index.csv. Each row goes out in one O_APPEND write, and a torn last line
// left by a crash is cut off on open, so a reader never sees half a row.
class VideoIndex {
 public:
  // Loads the file names already indexed (none if the file does not exist yet).
  explicit VideoIndex(std::filesystem::path csv);

  // Appends the row; false (nothing written) when its file is already indexed.
  // @throws std::runtime_error when the file cannot be written.
  bool Append(const VideoIndexRow& row);

  const std::set<std::string>& files() const { return files_; }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  std::set<std::string> files_;
};

}  // namespace bdrl::sim
