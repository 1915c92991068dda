#include "review/reel.h"

#include <cmath>
#include <stdexcept>

#include "render_service/video_writer.h"
#include "review/video_reader.h"

namespace bdrl::review {

Reel WriteReel(const std::vector<VideoIndexRow>& rows, const std::filesystem::path& videos_dir,
               const std::string& out_path) {
  if (rows.empty()) throw std::invalid_argument("reel: no videos selected");
  const VideoInfo first = ProbeVideo((videos_dir / rows[0].file).string());
  Reel reel;
  // yuv420p needs even sizes; the render service only writes even ones.
  reel.width = first.width - first.width % 2;
  reel.height = first.height - first.height % 2;
  if (reel.width <= 0 || reel.height <= 0) {
    throw std::runtime_error(rows[0].file + ": no picture size");
  }
  reel.fps = std::max(
      1, static_cast<int>(std::lround(static_cast<double>(first.fps_num) / first.fps_den)));
  sim::VideoOptions options;
  options.width = reel.width;
  options.height = reel.height;
  options.fps = reel.fps;
  sim::VideoWriter writer(out_path, options);
  reel.codec = writer.codec_name();
  for (const VideoIndexRow& row : rows) {
    const int decoded =
        DecodeVideo((videos_dir / row.file).string(), reel.width, reel.height,
                    [&](int, const RgbImage& rgb) { writer.WriteFrame(rgb.pixels.data()); });
    if (decoded != row.frames) {
      reel.warnings.push_back(row.file + ": " + std::to_string(decoded) +
                              " frames decoded, the index says " + std::to_string(row.frames));
    }
  }
  writer.Close();
  reel.frames = writer.frames_written();
  return reel;
}

}  // namespace bdrl::review
