#include "render_service/video_index.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <utility>

#include "bdrl/sim_command_t.hpp"

namespace bdrl::sim {

namespace fs = std::filesystem;

VideoIdentity IdentityOf(const RecordedEpisode& e) {
  return {e.evaluation, e.eval_episode, e.episode, e.env_id};
}

std::string VideoFileName(const VideoIdentity& id) {
  char name[160];
  if (id.evaluation == 0) {
    std::snprintf(name, sizeof(name), "train_ep%06" PRId64 "_env%d.mp4", id.episode, id.env_id);
  } else {
    std::snprintf(name, sizeof(name), "eval%03d_after%06" PRId64 "_ep%02d_env%d.mp4", id.evaluation,
                  id.episode, id.eval_episode, id.env_id);
  }
  return name;
}

fs::path FreeVideoPath(const fs::path& wanted, const std::set<std::string>& taken) {
  const auto free = [&](const fs::path& p) {
    return !fs::exists(p) && taken.count(p.filename().string()) == 0;
  };
  if (free(wanted)) return wanted;
  const std::string stem = wanted.stem().string(), ext = wanted.extension().string();
  for (int k = 2;; ++k) {
    fs::path p = wanted.parent_path() / (stem + "_" + std::to_string(k) + ext);
    if (free(p)) return p;
  }
}

VideoIndexRow MakeIndexRow(const std::string& file, const RecordedEpisode& e, int frames,
                           bool success, double episode_return) {
  VideoIndexRow row;
  row.file = file;
  row.id = IdentityOf(e);
  row.success = success;
  row.episode_return = episode_return;
  row.frames = frames;
  // Step 0 is the reset: no action led there.
  int steps = 0, bayes = 0;
  for (const EpisodeFrame& f : e.frames) {
    if (f.step == 0) continue;
    ++steps;
    row.mean_u_model += f.uncertainty[0];
    row.mean_u_aleatoric += f.uncertainty[1];
    row.mean_u_reward += f.uncertainty[2];
    bayes += f.source == sim_command_t::SOURCE_BAYES ? 1 : 0;
  }
  if (steps > 0) {
    row.mean_u_model /= steps;
    row.mean_u_aleatoric /= steps;
    row.mean_u_reward /= steps;
    row.bayes_share = static_cast<double>(bayes) / steps;
  }
  return row;
}

namespace {

void WriteAll(int fd, const std::string& text, const fs::path& path) {
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      throw std::runtime_error("cannot write " + path.string() + ": " + std::strerror(errno));
    }
    done += static_cast<size_t>(n);
  }
}

}  // namespace

VideoIndex::VideoIndex(fs::path csv) : path_(std::move(csv)) {
  std::ifstream in(path_, std::ios::binary);
  if (!in) return;
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t complete = text.rfind('\n') == std::string::npos ? 0 : text.rfind('\n') + 1;
  if (complete != text.size()) fs::resize_file(path_, complete);  // a torn row from a crash
  size_t start = 0;
  bool header = true;
  while (start < complete) {
    const size_t end = text.find('\n', start);
    const std::string line = text.substr(start, end - start);
    start = end + 1;
    if (header) {
      header = false;
      continue;
    }
    files_.insert(line.substr(0, line.find(',')));
  }
}

bool VideoIndex::Append(const VideoIndexRow& row) {
  if (files_.count(row.file) != 0) return false;
  const int fd = ::open(path_.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) {
    throw std::runtime_error("cannot open " + path_.string() + ": " + std::strerror(errno));
  }
  char values[512];
  std::snprintf(values, sizeof(values), ",%s,%" PRId64 ",%d,%d,%d,%d,%.6g,%d,%.6g,%.6g,%.6g,%.6g\n",
                row.id.evaluation == 0 ? "train" : "eval", row.id.episode, row.id.evaluation,
                row.id.eval_episode, row.id.env_id, row.success ? 1 : 0, row.episode_return,
                row.frames, row.mean_u_model, row.mean_u_aleatoric, row.mean_u_reward,
                row.bayes_share);
  std::string text = row.file + values;
  // The header goes with the first row, in the same write.
  if (::lseek(fd, 0, SEEK_END) == 0) text = std::string(kVideoIndexHeader) + "\n" + text;
  try {
    WriteAll(fd, text, path_);
  } catch (...) {
    ::close(fd);
    throw;
  }
  ::close(fd);
  files_.insert(row.file);
  return true;
}

}  // namespace bdrl::sim
