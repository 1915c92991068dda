// Pictures for the contact sheet: an RGB24 image, rectangles, text in a built-in 5x7 bitmap
// font, and a PNG encoder (zlib's deflate; 8-bit RGB, no interlace).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace bdrl::review {

// An RGB24 picture, top row first.
struct RgbImage {
  int width = 0, height = 0;
  std::vector<uint8_t> pixels;  // width * height * 3

  RgbImage() = default;
  RgbImage(int w, int h, uint8_t fill = 0)
      : width(w), height(h), pixels(static_cast<size_t>(w) * h * 3, fill) {}
  uint8_t* at(int x, int y) { return &pixels[(static_cast<size_t>(y) * width + x) * 3]; }
  const uint8_t* at(int x, int y) const {
    return &pixels[(static_cast<size_t>(y) * width + x) * 3];
  }
};

struct Rgb {
  uint8_t r = 0, g = 0, b = 0;
};

void FillRect(RgbImage* image, int x0, int y0, int w, int h, Rgb color);

// Copies `src` with its top-left corner at (x0, y0); what falls outside is cut off.
void Blit(const RgbImage& src, int x0, int y0, RgbImage* dst);

inline constexpr int kGlyphWidth = 5, kGlyphHeight = 7, kGlyphAdvance = 6;

// Draws printable ASCII (anything else as '?') with its top-left at (x, y), each font pixel a
// scale x scale square; text past the right edge is cut off.
void DrawText(RgbImage* image, int x, int y, const std::string& text, int scale, Rgb color);

// Width of `text` drawn at `scale`, in pixels.
int TextWidth(const std::string& text, int scale);

// The PNG file's bytes.
std::vector<uint8_t> EncodePng(const RgbImage& image);

// Writes <path>.part and renames it to path.
// @throws std::runtime_error when the file cannot be written.
void WritePng(const std::string& path, const RgbImage& image);

}  // namespace bdrl::review
