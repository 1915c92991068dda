// Reading the videos back with FFmpeg's libraries: libavformat demuxes, libavcodec decodes,
// libswscale converts (and scales) every frame to RGB24. One decoder thread: the tool may run
// beside a training run.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "review/image.h"

namespace bdrl::review {

struct VideoInfo {
  int width = 0, height = 0;
  int fps_num = 25, fps_den = 1;  // the stream's frame rate (25/1 when the file has none)
  int64_t frames = 0;             // frames the container lists (0: unknown)
  std::string codec;
};

// @throws std::runtime_error naming the file and FFmpeg's message.
VideoInfo ProbeVideo(const std::string& path);

// Decodes every frame in order and hands it to `frame` (index from 0) as RGB24 of
// out_width x out_height (0, 0: the video's own size). Returns the number of frames decoded.
// @throws std::runtime_error naming the file and FFmpeg's message.
int DecodeVideo(const std::string& path, int out_width, int out_height,
                const std::function<void(int index, const RgbImage& rgb)>& frame);

}  // namespace bdrl::review
