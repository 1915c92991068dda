// EpisodeRenderer and VideoWriter: a seeded, scripted FetchPush episode rendered off-screen
// (OSMesa) and encoded to MP4, then checked with ffprobe/ffmpeg: frame count, size, codec,
// non-blank and changing pictures, the overlay, and a golden frame.
//
// Golden image: tests/data/render_push_seed7_frame10.ppm is frame 10 without overlay,
// box-filtered 4x down to 120x120, compared as a whole and block by block (a frame without the
// goal marker fails it). Regenerate it (after a deliberate change to the models, the camera or the
// renderer) with
//   BDRL_UPDATE_GOLDEN=1 build/tests/render_service_render_test --gtest_filter='*Golden*'
#include "render_service/episode_renderer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "render_service/video_writer.h"
#include "sim_service/fetch_env.h"

namespace bdrl::sim {
namespace {

namespace fs = std::filesystem;
using Image = std::vector<uint8_t>;  // RGB24, top row first
using Vec3 = std::array<double, 3>;

constexpr int kSize = 480;
constexpr int kGoldenScale = 4;
// Blocks of the golden comparison (kGoldenTile x kGoldenTile thumbnail pixels) and the largest
// mean difference one block may show.
constexpr int kGoldenTile = 4;
constexpr double kGoldenTileTolerance = 10.0;
constexpr uint64_t kSeed = 7;
// Frame 10: the gripper hides the goal marker in frame 0, not here (68 of its pixels show).
constexpr int kGoldenFrame = 10;
const char* const kGoldenPath = BDRL_SOURCE_DIR "/tests/data/render_push_seed7_frame10.ppm";

// A push controller: get behind the object (seen from the goal), then drive it to the goal.
std::vector<EpisodeFrame> RecordPushEpisode(uint64_t seed) {
  FetchEnv env(TaskId::kPush);
  env.Reset(seed);
  std::vector<EpisodeFrame> frames;
  auto record = [&](double reward, bool success) {
    EpisodeFrame f;
    f.qpos.resize(static_cast<size_t>(env.nq()));
    env.GetQpos(f.qpos.data());
    f.desired_goal = env.desired_goal();
    f.step = env.elapsed_steps();
    f.reward = reward;
    f.success = success;
    f.uncertainty = {0.01 * f.step, 0.002 * f.step, 0.5};
    frames.push_back(f);
  };
  record(0.0, IsSuccess(env.achieved_goal().data(), env.desired_goal().data()));
  for (int t = 0; t < kMaxEpisodeSteps; ++t) {
    const std::vector<double>& obs = env.observation();
    const Vec3 grip{obs[0], obs[1], obs[2]}, object{obs[3], obs[4], obs[5]};
    const Vec3& goal = env.desired_goal();
    Vec3 dir{goal[0] - object[0], goal[1] - object[1], 0.0};
    const double norm = std::max(std::hypot(dir[0], dir[1]), 1e-6);
    Vec3 target = object;
    if (t < 15) {
      for (int i = 0; i < 2; ++i) target[i] -= 0.06 * dir[i] / norm;
    } else {
      target = {goal[0], goal[1], object[2]};
    }
    double action[kActionDim] = {0.0, 0.0, 0.0, -1.0};
    for (int i = 0; i < 3; ++i) action[i] = std::clamp(10.0 * (target[i] - grip[i]), -1.0, 1.0);
    const StepResult r = env.Step(action);
    record(r.reward, r.success);
  }
  return frames;
}

fs::path TempDir() {
  const fs::path dir = fs::temp_directory_path() / ("bdrl_render_test_" + std::to_string(getpid()));
  fs::create_directories(dir);
  return dir;
}

// Runs a command and returns its standard output.
std::string Capture(const std::string& command) {
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) throw std::runtime_error("cannot run " + command);
  std::string out;
  char buffer[1 << 16];
  size_t n;
  while ((n = fread(buffer, 1, sizeof(buffer), pipe)) > 0) out.append(buffer, n);
  if (pclose(pipe) != 0) throw std::runtime_error("command failed: " + command);
  return out;
}

// ffprobe's key=value lines for the first video stream (frames counted by decoding).
std::map<std::string, std::string> Probe(const fs::path& path) {
  const std::string out = Capture(
      "ffprobe -v error -count_frames -select_streams v:0 -show_entries "
      "stream=codec_name,width,height,pix_fmt,nb_read_frames -of default=noprint_wrappers=1 '" +
      path.string() + "'");
  std::map<std::string, std::string> fields;
  size_t start = 0;
  while (start < out.size()) {
    const size_t end = out.find('\n', start);
    const std::string line = out.substr(start, end - start);
    const size_t eq = line.find('=');
    if (eq != std::string::npos) fields[line.substr(0, eq)] = line.substr(eq + 1);
    start = end == std::string::npos ? out.size() : end + 1;
  }
  return fields;
}

// Decodes frame `index` of the video to RGB24 with the ffmpeg program.
Image DecodeFrame(const fs::path& path, int index) {
  const std::string raw = Capture("ffmpeg -v error -i '" + path.string() + "' -vf 'select=eq(n\\," +
                                  std::to_string(index) +
                                  ")' -fps_mode passthrough -frames:v 1 -f rawvideo "
                                  "-pix_fmt rgb24 -");
  return Image(raw.begin(), raw.end());
}

double MeanAbsDiff(const Image& a, const Image& b) {
  double sum = 0.0;
  for (size_t i = 0; i < a.size(); ++i) sum += std::abs(int{a[i]} - int{b[i]});
  return sum / static_cast<double>(a.size());
}

// Pixels where some channel differs by more than `threshold`.
int ChangedPixels(const Image& a, const Image& b, int threshold = 30) {
  int changed = 0;
  for (size_t i = 0; i + 2 < a.size(); i += 3) {
    bool differs = false;
    for (size_t c = 0; c < 3; ++c) differs |= std::abs(int{a[i + c]} - int{b[i + c]}) > threshold;
    changed += differs ? 1 : 0;
  }
  return changed;
}

double Variance(const Image& image) {
  double sum = 0.0, sum2 = 0.0;
  for (uint8_t v : image) {
    sum += v;
    sum2 += static_cast<double>(v) * v;
  }
  const double n = static_cast<double>(image.size());
  return sum2 / n - (sum / n) * (sum / n);
}

// The w x h rectangle at (x0, y0) of a kSize x kSize image.
Image Crop(const Image& image, int x0, int y0, int w, int h) {
  Image out;
  for (int y = y0; y < y0 + h; ++y) {
    const auto row = image.begin() + 3 * (y * kSize + x0);
    out.insert(out.end(), row, row + 3 * w);
  }
  return out;
}

Image Downscale(const Image& image, int scale) {
  const int n = kSize / scale;
  Image out(static_cast<size_t>(3 * n * n));
  for (int y = 0; y < n; ++y) {
    for (int x = 0; x < n; ++x) {
      for (int c = 0; c < 3; ++c) {
        int sum = 0;
        for (int dy = 0; dy < scale; ++dy) {
          for (int dx = 0; dx < scale; ++dx) {
            sum += image[static_cast<size_t>(3 * ((y * scale + dy) * kSize + x * scale + dx) + c)];
          }
        }
        out[static_cast<size_t>(3 * (y * n + x) + c)] =
            static_cast<uint8_t>((sum + scale * scale / 2) / (scale * scale));
      }
    }
  }
  return out;
}

void WritePpm(const std::string& path, const Image& image, int size) {
  std::ofstream out(path, std::ios::binary);
  out << "P6\n" << size << " " << size << "\n255\n";
  out.write(reinterpret_cast<const char*>(image.data()),
            static_cast<std::streamsize>(image.size()));
}

Image ReadPpm(const std::string& path, int size) {
  std::ifstream in(path, std::ios::binary);
  std::string magic;
  int w = 0, h = 0, max = 0;
  in >> magic >> w >> h >> max;
  in.get();
  if (!in || magic != "P6" || w != size || h != size || max != 255) return {};
  Image image(static_cast<size_t>(3 * size * size));
  in.read(reinterpret_cast<char*>(image.data()), static_cast<std::streamsize>(image.size()));
  return in ? image : Image{};
}

class RenderTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    renderer_ = new EpisodeRenderer(TaskId::kPush);
    frames_ = new std::vector<EpisodeFrame>(RecordPushEpisode(kSeed));
  }
  static void TearDownTestSuite() {
    delete renderer_;
    delete frames_;
  }
  Image Render(const EpisodeFrame& f, const OverlayText* overlay) {
    Image rgb(3 * kSize * kSize);
    renderer_->RenderFrame(f.qpos.data(), f.desired_goal.data(), overlay, rgb.data());
    return rgb;
  }
  static EpisodeRenderer* renderer_;
  static std::vector<EpisodeFrame>* frames_;
};

EpisodeRenderer* RenderTest::renderer_ = nullptr;
std::vector<EpisodeFrame>* RenderTest::frames_ = nullptr;

TEST_F(RenderTest, EpisodeVideoHas51FramesOf480x480InH264) {
  const fs::path path = TempDir() / "push.mp4";
  const EpisodeVideo video = renderer_->RenderEpisode(12, *frames_, path.string());
  ASSERT_TRUE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path.string() + ".part"));
  EXPECT_EQ(video.num_frames, kMaxEpisodeSteps + 1);
  double expected_return = 0.0;
  for (const EpisodeFrame& f : *frames_) expected_return += f.reward;
  EXPECT_DOUBLE_EQ(video.episode_return, expected_return);
  EXPECT_EQ(video.success, frames_->back().success);

  const auto probe = Probe(path);
  EXPECT_EQ(probe.at("nb_read_frames"), "51");
  EXPECT_EQ(probe.at("width"), "480");
  EXPECT_EQ(probe.at("height"), "480");
  EXPECT_EQ(probe.at("pix_fmt"), "yuv420p");
  // Debian bookworm's libavcodec has libx264; mpeg4 is the documented fallback.
  EXPECT_EQ(probe.at("codec_name"), video.codec == "libx264" ? "h264" : "mpeg4");
  EXPECT_EQ(video.codec, "libx264");

  // Decoded pictures: not blank, and the arm moved between the first and the last frame.
  const Image first = DecodeFrame(path, 0), last = DecodeFrame(path, kMaxEpisodeSteps);
  ASSERT_EQ(first.size(), static_cast<size_t>(3 * kSize * kSize));
  ASSERT_EQ(last.size(), first.size());
  // A blank frame has variance 0; these frames have about 2900.
  EXPECT_GT(Variance(first), 1000.0);
  EXPECT_GT(Variance(last), 1000.0);
  // Below the overlay strip, so the change is the scene's (about 4 here, 0 for a still arm).
  EXPECT_GT(MeanAbsDiff(Crop(first, 0, 120, kSize, 360), Crop(last, 0, 120, kSize, 360)), 1.0);
  // The video is the rendered frame up to compression error.
  OverlayText text;
  text.label.episode = 12;
  text.success = frames_->front().success;
  text.uncertainty = frames_->front().uncertainty;
  EXPECT_LT(MeanAbsDiff(first, Render(frames_->front(), &text)), 3.0);
  fs::remove_all(path.parent_path());
}

// The largest mean absolute difference over the tile x tile blocks of two n x n images: a
// small object missing or misplaced (the goal marker: a few thumbnail pixels) moves one block's
// mean by tens, where it moves the whole image's mean by well under 1.
double MaxTileDiff(const Image& a, const Image& b, int n, int tile) {
  double worst = 0.0;
  for (int y0 = 0; y0 < n; y0 += tile) {
    for (int x0 = 0; x0 < n; x0 += tile) {
      double sum = 0.0;
      int count = 0;
      for (int y = y0; y < std::min(n, y0 + tile); ++y) {
        for (int x = x0; x < std::min(n, x0 + tile); ++x) {
          for (int c = 0; c < 3; ++c) {
            const auto i = static_cast<size_t>(3 * (y * n + x) + c);
            sum += std::abs(int{a[i]} - int{b[i]});
            ++count;
          }
        }
      }
      worst = std::max(worst, sum / count);
    }
  }
  return worst;
}

TEST_F(RenderTest, FrameMatchesGolden) {
  const EpisodeFrame& frame = (*frames_)[kGoldenFrame];
  const Image small = Downscale(Render(frame, nullptr), kGoldenScale);
  const int n = kSize / kGoldenScale;
  if (std::getenv("BDRL_UPDATE_GOLDEN") != nullptr) WritePpm(kGoldenPath, small, n);
  const Image golden = ReadPpm(kGoldenPath, n);
  ASSERT_FALSE(golden.empty()) << "cannot read " << kGoldenPath;
  // Software GL is deterministic here; the tolerances absorb other Mesa versions' rounding.
  EXPECT_LT(MeanAbsDiff(small, golden), 2.0);
  EXPECT_LT(MaxTileDiff(small, golden, n, kGoldenTile), kGoldenTileTolerance);
  // The same frame without its goal marker (the goal moved far out of view) must fail.
  EpisodeFrame no_marker = frame;
  no_marker.desired_goal[2] += 100.0;
  const Image without = Downscale(Render(no_marker, nullptr), kGoldenScale);
  std::printf(
      "golden: mean %.3f, worst %dx%d tile %.2f; without the goal marker: mean %.3f, "
      "worst tile %.2f\n",
      MeanAbsDiff(small, golden), kGoldenTile, kGoldenTile,
      MaxTileDiff(small, golden, n, kGoldenTile), MeanAbsDiff(without, golden),
      MaxTileDiff(without, golden, n, kGoldenTile));
  EXPECT_GT(MaxTileDiff(without, golden, n, kGoldenTile), kGoldenTileTolerance);
}

TEST_F(RenderTest, OverlayChangesOnlyItsStripAndFollowsTheValues) {
  const EpisodeFrame& f = (*frames_)[10];
  const Image plain = Render(f, nullptr);
  OverlayText a;
  a.label.episode = 3;
  a.step = 10;
  a.return_so_far = -10.0;
  a.uncertainty = {0.1, 0.2, 0.3};
  OverlayText b = a;
  b.step = 47;
  b.uncertainty = {0.9, 0.8, 0.7};
  const Image with_a = Render(f, &a), with_b = Render(f, &b);
  // Top strip (left and right boxes) differs; the lower half is untouched.
  EXPECT_GT(MeanAbsDiff(Crop(with_a, 0, 0, 160, 60), Crop(plain, 0, 0, 160, 60)), 10.0);
  EXPECT_GT(MeanAbsDiff(Crop(with_a, 320, 0, 160, 50), Crop(plain, 320, 0, 160, 50)), 10.0);
  EXPECT_EQ(MeanAbsDiff(Crop(with_a, 0, 240, 480, 240), Crop(plain, 0, 240, 480, 240)), 0.0);
  // Different step and uncertainties print different text (about 110 pixels change).
  EXPECT_GT(ChangedPixels(Crop(with_a, 0, 0, 480, 120), Crop(with_b, 0, 0, 480, 120)), 40);
}

TEST_F(RenderTest, OverlayShowsKindAlgorithmBayesAndActionSource) {
  const EpisodeFrame& f = (*frames_)[10];
  OverlayText train;
  train.label.episode = 100;
  train.label.algorithm = "sac";
  train.step = 10;
  OverlayText eval = train;
  eval.label.evaluation = 3;
  eval.label.eval_episode = 4;
  OverlayText bayes = train;
  bayes.label.bayes = true;
  OverlayText bayesian_step = bayes;
  bayesian_step.source = 1;
  const Image t = Render(f, &train), e = Render(f, &eval), b = Render(f, &bayes),
              s = Render(f, &bayesian_step);
  const auto strip = [](const Image& image) { return Crop(image, 0, 0, 480, 120); };
  EXPECT_GT(ChangedPixels(strip(t), strip(e)), 40);  // "training" -> "EVALUATION 3, ep 4"
  EXPECT_GT(ChangedPixels(strip(t), strip(b)), 10);  // Bayes off -> on
  EXPECT_GT(ChangedPixels(strip(b), strip(s)), 40);  // action policy -> Bayesian
}

TEST_F(RenderTest, GoalMarkerFollowsTheGoal) {
  EpisodeFrame moved = frames_->front();
  moved.desired_goal[1] += 0.15;
  // The red sphere (radius 2 cm) leaves one place and appears at another (about 50 pixels).
  EXPECT_GT(ChangedPixels(Render(frames_->front(), nullptr), Render(moved, nullptr)), 20);
}

TEST_F(RenderTest, BadFramesThrow) {
  std::vector<EpisodeFrame> short_qpos(1, frames_->front());
  short_qpos[0].qpos.pop_back();
  const fs::path path = TempDir() / "bad.mp4";
  EXPECT_THROW(renderer_->RenderEpisode(0, short_qpos, path.string()), std::invalid_argument);
  EXPECT_THROW(renderer_->RenderEpisode(0, {}, path.string()), std::invalid_argument);
  EpisodeFrame nan = frames_->front();
  nan.qpos[0] = std::nan("");
  Image rgb(3 * kSize * kSize);
  EXPECT_THROW(
      renderer_->RenderFrame(nan.qpos.data(), nan.desired_goal.data(), nullptr, rgb.data()),
      std::invalid_argument);
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path.string() + ".part"));
  fs::remove_all(path.parent_path());
}

TEST(VideoWriterTest, UnclosedWriterLeavesNoFile) {
  const fs::path path = TempDir() / "unclosed.mp4";
  {
    VideoWriter writer(path.string(), VideoOptions{});
    const Image grey(3 * kSize * kSize, 128);
    writer.WriteFrame(grey.data());
    EXPECT_TRUE(fs::exists(path.string() + ".part"));
  }
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path.string() + ".part"));
  VideoOptions odd;
  odd.width = 481;
  EXPECT_THROW(VideoWriter(path.string(), odd), std::invalid_argument);
  EXPECT_THROW(VideoWriter("/nonexistent/dir/x.mp4", VideoOptions{}), std::runtime_error);
  fs::remove_all(path.parent_path());
}

}  // namespace
}  // namespace bdrl::sim
