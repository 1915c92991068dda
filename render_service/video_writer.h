// VideoWriter: RGB frames to an MP4 file with FFmpeg's libraries (libavformat + libavcodec).
// H.264 through libx264 when this libavcodec has it, else MPEG-4 part 2 (the encoder is named
// by codec_name()). Pixels are converted to yuv420p with libswscale. The file is written under
// a temporary name (<path>.part) and renamed to <path> by Close(), so a reader never sees a
// half-written video; a writer destroyed without Close() removes its temporary file.
#pragma once

#include <cstdint>
#include <string>

struct AVFormatContext;
struct AVCodecContext;
struct AVFrame;
struct AVPacket;
struct SwsContext;
struct AVStream;

namespace bdrl::sim {

struct VideoOptions {
  int width = 480;                  // pixels; must be even (yuv420p)
  int height = 480;                 // pixels; must be even
  int fps = 25;                     // frames per second (also the time base)
  std::string encoder = "libx264";  // tried first; "mpeg4" is the fallback
  std::string preset = "veryfast";  // libx264 speed/size trade-off
  int crf = 23;                     // libx264 constant quality (lower is better)
  int threads = 1;                  // encoder threads: the renderer must not take the cores
};

class VideoWriter {
 public:
  // Opens <path>.part and writes the header.
  // @throws std::invalid_argument on bad options, std::runtime_error with FFmpeg's message.
  VideoWriter(const std::string& path, const VideoOptions& options = {});
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  // Encodes one frame: width * height * 3 bytes, RGB24, top row first.
  void WriteFrame(const uint8_t* rgb);
  // Flushes the encoder, writes the trailer and renames <path>.part to <path>.
  void Close();

  const std::string& path() const { return path_; }
  const std::string& codec_name() const { return codec_name_; }
  int frames_written() const { return frames_written_; }

 private:
  void OpenEncoder();
  void Encode(AVFrame* frame);  // nullptr flushes
  void Release();

  std::string path_, temp_path_, codec_name_;
  VideoOptions options_;
  AVFormatContext* format_ = nullptr;
  AVCodecContext* codec_ = nullptr;
  AVStream* stream_ = nullptr;
  AVFrame* frame_ = nullptr;
  AVPacket* packet_ = nullptr;
  SwsContext* sws_ = nullptr;
  int frames_written_ = 0;
  bool closed_ = false;
};

}  // namespace bdrl::sim
