// The reel: the selected videos decoded one after another and encoded into one MP4 with the
// render service's VideoWriter (libx264, else MPEG-4 part 2), at the first video's size and
// frame rate; a video of another size is scaled to it. The reel holds every decoded frame.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "review/video_review.h"

namespace bdrl::review {

struct Reel {
  int frames = 0;  // frames written: the sum of the frames decoded from each video
  int width = 0, height = 0, fps = 0;
  std::string codec;
  std::vector<std::string> warnings;  // videos whose decoded length differs from the index
};

// @throws std::invalid_argument for no rows, std::runtime_error when a video does not decode
//         or the reel cannot be written (no file is left behind then).
Reel WriteReel(const std::vector<VideoIndexRow>& rows, const std::filesystem::path& videos_dir,
               const std::string& out_path);

}  // namespace bdrl::review
