#include "review/contact_sheet.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "review/video_reader.h"

namespace bdrl::review {

namespace {
constexpr Rgb kBackground{24, 24, 24}, kCaptionBand{48, 48, 48}, kText{235, 235, 235},
    kFailure{255, 120, 100}, kSuccess{120, 230, 120};
}  // namespace

std::array<int, 2> ThumbOrigin(const ContactSheetOptions& options, int thumb_height, int row,
                               int k) {
  const int row_height = options.caption_height() + thumb_height + options.pad;
  return {options.pad + k * (options.thumb_width + options.pad),
          options.pad + row * row_height + options.caption_height()};
}

std::string Caption(int position, const VideoIndexRow& row, const std::array<int, 3>& frames) {
  char text[512];
  std::snprintf(text, sizeof(text), "%d. %s  %s  success %s  return %.2f  frames %d/%d/%d",
                position, row.file.c_str(), KindOf(row).c_str(), row.success ? "yes" : "no",
                row.episode_return, frames[0], frames[1], frames[2]);
  return text;
}

ContactSheet MakeContactSheet(const std::vector<VideoIndexRow>& rows,
                              const std::filesystem::path& videos_dir,
                              const ContactSheetOptions& options) {
  if (rows.empty()) throw std::invalid_argument("contact sheet: no videos selected");
  if (options.thumb_width < 8 || options.thumb_width > 4096 || options.thumb_height < 0 ||
      options.thumb_height > 4096 || options.pad < 0 || options.text_scale < 1) {
    throw std::invalid_argument("contact sheet: bad thumbnail size or padding");
  }
  ContactSheet sheet;
  sheet.thumb_width = options.thumb_width;
  sheet.thumb_height = options.thumb_height;
  if (sheet.thumb_height == 0) {
    const VideoInfo first = ProbeVideo((videos_dir / rows[0].file).string());
    sheet.thumb_height =
        std::max(1, static_cast<int>(std::lround(static_cast<double>(options.thumb_width) *
                                                 first.height / std::max(first.width, 1))));
  }
  const int n = static_cast<int>(rows.size());
  const int width = 3 * options.thumb_width + 4 * options.pad;
  const int height =
      options.pad + n * (options.caption_height() + sheet.thumb_height + options.pad);
  sheet.image = RgbImage(width, height);
  FillRect(&sheet.image, 0, 0, width, height, kBackground);

  for (int r = 0; r < n; ++r) {
    const VideoIndexRow& row = rows[static_cast<size_t>(r)];
    const std::string path = (videos_dir / row.file).string();
    const VideoInfo info = ProbeVideo(path);
    const int64_t listed = info.frames > 0 ? info.frames : row.frames;
    const int middle = static_cast<int>((listed - 1) / 2);
    RgbImage first, mid, last;
    const int decoded = DecodeVideo(path, sheet.thumb_width, sheet.thumb_height,
                                    [&](int index, const RgbImage& rgb) {
                                      if (index == 0) first = rgb;
                                      if (index == middle) mid = rgb;
                                      last = rgb;
                                    });
    if (decoded == 0) throw std::runtime_error(path + ": no frames decoded");
    std::array<int, 3> shown{0, middle, decoded - 1};
    if (decoded <= middle) {
      mid = last;
      shown[1] = decoded - 1;
    }
    if (decoded != row.frames) {
      sheet.warnings.push_back(row.file + ": " + std::to_string(decoded) +
                               " frames decoded, the index says " + std::to_string(row.frames));
    }
    sheet.frames.push_back(shown);

    const int band_y = ThumbOrigin(options, sheet.thumb_height, r, 0)[1] - options.caption_height();
    FillRect(&sheet.image, 0, band_y, width, options.caption_height(), kCaptionBand);
    const std::string caption = Caption(r + 1, row, shown);
    const int scale =
        TextWidth(caption, options.text_scale) <= width - 2 * options.pad ? options.text_scale : 1;
    const int text_y = band_y + (options.caption_height() - kGlyphHeight * scale) / 2;
    DrawText(&sheet.image, options.pad, text_y, caption, scale, kText);
    // A coloured mark at the left edge of the band: green for success, red for failure.
    FillRect(&sheet.image, 0, band_y, std::max(2, options.pad / 2), options.caption_height(),
             row.success ? kSuccess : kFailure);
    const RgbImage* thumbs[3] = {&first, &mid, &last};
    for (int k = 0; k < 3; ++k) {
      const auto [x, y] = ThumbOrigin(options, sheet.thumb_height, r, k);
      Blit(*thumbs[k], x, y, &sheet.image);
    }
  }
  return sheet;
}

}  // namespace bdrl::review
