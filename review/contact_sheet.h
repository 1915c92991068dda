// The contact sheet of a selection of videos: one row per video, a caption (position, file,
// kind, success, return, frame numbers) above its first, middle and last frame.
//
// Layout (pixels): pad | thumb | pad | thumb | pad | thumb | pad across, so the width is
// 3 * thumb_width + 4 * pad; down, pad, then per video a caption band of caption_height() and
// the thumbnails of thumb_height, then pad: pad + n * (caption_height() + thumb_height + pad).
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "review/image.h"
#include "review/video_review.h"

namespace bdrl::review {

struct ContactSheetOptions {
  int thumb_width = 240;  // every frame scaled to this width
  int thumb_height = 0;   // 0: from the first video's aspect ratio
  int pad = 8;
  int text_scale = 2;  // font pixels per text pixel; 1 when the caption would not fit
  int caption_height() const { return kGlyphHeight * text_scale + 8; }
};

struct ContactSheet {
  RgbImage image;
  int thumb_width = 0, thumb_height = 0;
  std::vector<std::array<int, 3>> frames;  // per row: the frame numbers shown
  std::vector<std::string> warnings;       // videos whose decoded length differs from the index
};

// Where thumbnail k (0 first, 1 middle, 2 last) of row `row` starts.
std::array<int, 2> ThumbOrigin(const ContactSheetOptions& options, int thumb_height, int row,
                               int k);

// The caption of row `position` (from 1).
std::string Caption(int position, const VideoIndexRow& row, const std::array<int, 3>& frames);

// Decodes each video of `rows` (files in videos_dir) and lays out the sheet.
// @throws std::invalid_argument for no rows or bad sizes, std::runtime_error when a video
//         does not decode.
ContactSheet MakeContactSheet(const std::vector<VideoIndexRow>& rows,
                              const std::filesystem::path& videos_dir,
                              const ContactSheetOptions& options);

}  // namespace bdrl::review
