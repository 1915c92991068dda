// A small real run folder for the review tests: five short MP4 videos written by the render
// service's VideoWriter and their rows in videos/index.csv written by VideoIndex, as bdrl-render
// leaves them. Frame f of video v is split down the middle: the left half has VideoColor(v),
// the right half FrameColor(f), so a picture shows which video and which frame it came from.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "render_service/video_index.h"
#include "render_service/video_writer.h"

namespace bdrl::testing {

struct TestColor {
  int r, g, b;
};

inline TestColor VideoColor(int v) {
  static const TestColor kColors[] = {
      {220, 40, 40}, {40, 200, 40}, {40, 40, 220}, {220, 220, 40}, {200, 40, 200}};
  return kColors[v % 5];
}

inline TestColor FrameColor(int f) {
  const int grey = 10 + 30 * f;
  return {grey, grey, grey};
}

inline constexpr int kRunWidth = 64, kRunHeight = 48, kRunFps = 10;

// The rows of the test run, in index order. Sort orders they give:
//   failures:    2 0 3 1 4      u_model:  1 2 4 0 3     u_aleatoric: 4 0 2 3 1
//   u_reward:    1 4 3 0 2      last-eval: 3 4 1 0 2
inline std::vector<sim::VideoIndexRow> RunRows() {
  const auto row = [](int evaluation, int eval_episode, int64_t episode, int env, bool success,
                      double ret, int frames, double um, double ua, double ur) {
    sim::VideoIndexRow r;
    r.id = {evaluation, eval_episode, episode, env};
    r.file = sim::VideoFileName(r.id);
    r.success = success;
    r.episode_return = ret;
    r.frames = frames;
    r.mean_u_model = um;
    r.mean_u_aleatoric = ua;
    r.mean_u_reward = ur;
    r.bayes_share = 0.25;
    return r;
  };
  return {row(0, 0, 0, 0, false, -40, 5, 0.1, 0.4, 0.2),
          row(1, 0, 10, 0, true, -5, 7, 0.3, 0.1, 0.5),
          row(0, 0, 10, 0, false, -50, 6, 0.2, 0.3, 0.1),
          row(2, 0, 20, 0, false, -30, 8, 0.05, 0.2, 0.3),
          row(2, 1, 20, 1, true, -3, 4, 0.15, 0.5, 0.4)};
}

// <base>/bdrl_<name>_<pid>/ holding videos/ with the five videos and index.csv.
class VideoRun {
 public:
  explicit VideoRun(const std::string& name) {
    const char* tmp = std::getenv("TEST_TMPDIR");
    dir_ = std::filesystem::path(tmp != nullptr ? tmp : std::filesystem::temp_directory_path()) /
           ("bdrl_" + name + "_" + std::to_string(getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(videos());
    sim::VideoIndex index(videos() / "index.csv");
    const std::vector<sim::VideoIndexRow> rows = RunRows();
    for (size_t v = 0; v < rows.size(); ++v) {
      sim::VideoOptions options;
      options.width = kRunWidth;
      options.height = kRunHeight;
      options.fps = kRunFps;
      sim::VideoWriter writer((videos() / rows[v].file).string(), options);
      for (int f = 0; f < rows[v].frames; ++f) {
        const std::vector<uint8_t> frame = Frame(static_cast<int>(v), f);
        writer.WriteFrame(frame.data());
      }
      writer.Close();
      if (writer.frames_written() != rows[v].frames) throw std::runtime_error("short video");
      index.Append(rows[v]);
    }
  }
  ~VideoRun() { std::filesystem::remove_all(dir_); }
  VideoRun(const VideoRun&) = delete;
  VideoRun& operator=(const VideoRun&) = delete;

  static std::vector<uint8_t> Frame(int v, int f) {
    std::vector<uint8_t> rgb(static_cast<size_t>(kRunWidth) * kRunHeight * 3);
    for (int y = 0; y < kRunHeight; ++y) {
      for (int x = 0; x < kRunWidth; ++x) {
        const TestColor c = x < kRunWidth / 2 ? VideoColor(v) : FrameColor(f);
        uint8_t* p = &rgb[(static_cast<size_t>(y) * kRunWidth + x) * 3];
        p[0] = static_cast<uint8_t>(c.r);
        p[1] = static_cast<uint8_t>(c.g);
        p[2] = static_cast<uint8_t>(c.b);
      }
    }
    return rgb;
  }

  const std::filesystem::path& dir() const { return dir_; }
  std::filesystem::path videos() const { return dir_ / "videos"; }
  std::filesystem::path index() const { return videos() / "index.csv"; }

 private:
  std::filesystem::path dir_;
};

// Runs a shell command; its standard output, and its exit status in *status.
inline std::string RunCommand(const std::string& command, int* status) {
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) throw std::runtime_error("cannot run " + command);
  std::string out;
  char buffer[1 << 16];
  size_t n;
  while ((n = fread(buffer, 1, sizeof(buffer), pipe)) > 0) out.append(buffer, n);
  const int raw = pclose(pipe);
  *status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  return out;
}

}  // namespace bdrl::testing
