#include "render_service/video_writer.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/error.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

#include <cstdio>
#include <mutex>
#include <stdexcept>

namespace bdrl::sim {
namespace {

std::string FfmpegError(int code) {
  char text[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(code, text, sizeof(text));
  return text;
}

void Check(int code, const std::string& what, const std::string& path) {
  if (code < 0) {
    throw std::runtime_error("VideoWriter: " + what + " failed for " + path + ": " +
                             FfmpegError(code));
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Open
// ---------------------------------------------------------------------------------------------

VideoWriter::VideoWriter(const std::string& path, const VideoOptions& options)
    : path_(path), temp_path_(path + ".part"), options_(options) {
  if (options_.width <= 0 || options_.height <= 0 || options_.width % 2 != 0 ||
      options_.height % 2 != 0) {
    throw std::invalid_argument("VideoWriter: width and height must be positive and even");
  }
  if (options_.fps <= 0) throw std::invalid_argument("VideoWriter: fps must be positive");
  // libx264 prints per-file statistics at info level; keep warnings and errors only.
  static std::once_flag quiet;
  std::call_once(quiet, [] { av_log_set_level(AV_LOG_WARNING); });
  try {
    Check(avformat_alloc_output_context2(&format_, nullptr, "mp4", temp_path_.c_str()),
          "avformat_alloc_output_context2", path_);
    OpenEncoder();
    Check(avio_open(&format_->pb, temp_path_.c_str(), AVIO_FLAG_WRITE), "avio_open", temp_path_);
    Check(avformat_write_header(format_, nullptr), "avformat_write_header", path_);
  } catch (...) {
    Release();
    std::remove(temp_path_.c_str());
    throw;
  }
}

void VideoWriter::OpenEncoder() {
  const AVCodec* codec = avcodec_find_encoder_by_name(options_.encoder.c_str());
  if (codec == nullptr) codec = avcodec_find_encoder(AV_CODEC_ID_MPEG4);
  if (codec == nullptr) throw std::runtime_error("VideoWriter: no H.264 or MPEG-4 encoder");
  codec_name_ = codec->name;

  stream_ = avformat_new_stream(format_, nullptr);
  codec_ = avcodec_alloc_context3(codec);
  frame_ = av_frame_alloc();
  packet_ = av_packet_alloc();
  if (stream_ == nullptr || codec_ == nullptr || frame_ == nullptr || packet_ == nullptr) {
    throw std::runtime_error("VideoWriter: out of memory for " + path_);
  }
  codec_->width = options_.width;
  codec_->height = options_.height;
  codec_->time_base = AVRational{1, options_.fps};
  codec_->framerate = AVRational{options_.fps, 1};
  codec_->pix_fmt = AV_PIX_FMT_YUV420P;
  codec_->gop_size = options_.fps;  // a key frame every second, for seeking
  codec_->thread_count = options_.threads;
  if ((format_->oformat->flags & AVFMT_GLOBALHEADER) != 0) {
    codec_->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  }
  AVDictionary* settings = nullptr;
  if (codec_name_ == "libx264") {
    av_dict_set(&settings, "preset", options_.preset.c_str(), 0);
    av_dict_set_int(&settings, "crf", options_.crf, 0);
  } else {
    codec_->bit_rate = 4'000'000;  // MPEG-4 part 2 needs a rate; ample for 480x480 at 25 fps
  }
  const int opened = avcodec_open2(codec_, codec, &settings);
  av_dict_free(&settings);
  Check(opened, "avcodec_open2 (" + codec_name_ + ")", path_);
  Check(avcodec_parameters_from_context(stream_->codecpar, codec_),
        "avcodec_parameters_from_context", path_);
  stream_->time_base = codec_->time_base;

  frame_->format = AV_PIX_FMT_YUV420P;
  frame_->width = options_.width;
  frame_->height = options_.height;
  Check(av_frame_get_buffer(frame_, 0), "av_frame_get_buffer", path_);
  sws_ =
      sws_getContext(options_.width, options_.height, AV_PIX_FMT_RGB24, options_.width,
                     options_.height, AV_PIX_FMT_YUV420P, SWS_BILINEAR, nullptr, nullptr, nullptr);
  if (sws_ == nullptr) throw std::runtime_error("VideoWriter: sws_getContext failed");
}

// ---------------------------------------------------------------------------------------------
// Encode
// ---------------------------------------------------------------------------------------------

void VideoWriter::WriteFrame(const uint8_t* rgb) {
  if (closed_) throw std::logic_error("VideoWriter::WriteFrame after Close");
  Check(av_frame_make_writable(frame_), "av_frame_make_writable", path_);
  const uint8_t* const planes[1] = {rgb};
  const int strides[1] = {3 * options_.width};
  sws_scale(sws_, planes, strides, 0, options_.height, frame_->data, frame_->linesize);
  frame_->pts = frames_written_;
  Encode(frame_);
  ++frames_written_;
}

void VideoWriter::Encode(AVFrame* frame) {
  Check(avcodec_send_frame(codec_, frame), "avcodec_send_frame", path_);
  for (;;) {
    const int received = avcodec_receive_packet(codec_, packet_);
    if (received == AVERROR(EAGAIN) || received == AVERROR_EOF) return;
    Check(received, "avcodec_receive_packet", path_);
    // Every frame lasts one tick; without it the MP4 edit list cuts off the last frame.
    if (packet_->duration == 0) packet_->duration = 1;
    av_packet_rescale_ts(packet_, codec_->time_base, stream_->time_base);
    packet_->stream_index = stream_->index;
    // Takes the packet's reference and leaves packet_ blank for the next one.
    Check(av_interleaved_write_frame(format_, packet_), "av_interleaved_write_frame", path_);
  }
}

void VideoWriter::Close() {
  if (closed_) return;
  closed_ = true;
  try {
    Encode(nullptr);
    Check(av_write_trailer(format_), "av_write_trailer", path_);
    Check(avio_closep(&format_->pb), "avio_closep", temp_path_);
  } catch (...) {
    Release();
    std::remove(temp_path_.c_str());
    throw;
  }
  Release();
  if (std::rename(temp_path_.c_str(), path_.c_str()) != 0) {
    std::remove(temp_path_.c_str());
    throw std::runtime_error("VideoWriter: cannot rename " + temp_path_ + " to " + path_);
  }
}

// ---------------------------------------------------------------------------------------------
// Release
// ---------------------------------------------------------------------------------------------

void VideoWriter::Release() {
  sws_freeContext(sws_);
  sws_ = nullptr;
  av_frame_free(&frame_);
  av_packet_free(&packet_);
  avcodec_free_context(&codec_);
  if (format_ != nullptr) {
    if (format_->pb != nullptr) avio_closep(&format_->pb);
    avformat_free_context(format_);
    format_ = nullptr;
  }
}

VideoWriter::~VideoWriter() {
  if (!closed_) {
    Release();
    std::remove(temp_path_.c_str());
  }
}

}  // namespace bdrl::sim
