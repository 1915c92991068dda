#include "review/video_reader.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/error.h>
#include <libswscale/swscale.h>
}

#include <memory>
#include <mutex>
#include <stdexcept>

namespace bdrl::review {
namespace {

std::string FfmpegError(int code) {
  char text[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(code, text, sizeof(text));
  return text;
}

void Check(int code, const std::string& what, const std::string& path) {
  if (code < 0) throw std::runtime_error(path + ": " + what + " failed: " + FfmpegError(code));
}

// The open input, its video stream and a decoder for it; everything freed on destruction.
class Input {
 public:
  explicit Input(const std::string& path) : path_(path) {
    static std::once_flag quiet;
    std::call_once(quiet, [] { av_log_set_level(AV_LOG_ERROR); });
    try {
      Open();
    } catch (...) {
      Release();
      throw;
    }
  }
  ~Input() { Release(); }
  Input(const Input&) = delete;
  Input& operator=(const Input&) = delete;

  void Open() {
    Check(avformat_open_input(&format_, path_.c_str(), nullptr, nullptr), "avformat_open_input",
          path_);
    Check(avformat_find_stream_info(format_, nullptr), "avformat_find_stream_info", path_);
    const AVCodec* codec = nullptr;
    stream_index_ = av_find_best_stream(format_, AVMEDIA_TYPE_VIDEO, -1, -1, &codec, 0);
    Check(stream_index_, "finding a video stream", path_);
    stream_ = format_->streams[stream_index_];
    codec_ = avcodec_alloc_context3(codec);
    if (codec_ == nullptr) throw std::runtime_error(path_ + ": out of memory");
    Check(avcodec_parameters_to_context(codec_, stream_->codecpar), "avcodec_parameters_to_context",
          path_);
    codec_->thread_count = 1;
    Check(avcodec_open2(codec_, codec, nullptr), "avcodec_open2", path_);
  }
  void Release() {
    avcodec_free_context(&codec_);
    avformat_close_input(&format_);
  }

  const std::string path_;
  AVFormatContext* format_ = nullptr;
  AVStream* stream_ = nullptr;
  AVCodecContext* codec_ = nullptr;
  int stream_index_ = -1;
};

}  // namespace

VideoInfo ProbeVideo(const std::string& path) {
  Input in(path);
  VideoInfo info;
  info.width = in.codec_->width;
  info.height = in.codec_->height;
  AVRational rate = in.stream_->avg_frame_rate;
  if (rate.num <= 0 || rate.den <= 0) rate = in.stream_->r_frame_rate;
  if (rate.num > 0 && rate.den > 0) {
    info.fps_num = rate.num;
    info.fps_den = rate.den;
  }
  info.frames = in.stream_->nb_frames;
  info.codec = in.codec_->codec != nullptr ? in.codec_->codec->name : "";
  return info;
}

int DecodeVideo(const std::string& path, int out_width, int out_height,
                const std::function<void(int, const RgbImage&)>& frame) {
  Input in(path);
  const std::unique_ptr<AVPacket, void (*)(AVPacket*)> packet(
      av_packet_alloc(), [](AVPacket* p) { av_packet_free(&p); });
  const std::unique_ptr<AVFrame, void (*)(AVFrame*)> decoded(av_frame_alloc(),
                                                             [](AVFrame* f) { av_frame_free(&f); });
  if (!packet || !decoded) throw std::runtime_error(path + ": out of memory");
  SwsContext* sws = nullptr;
  RgbImage rgb;
  int count = 0;
  const auto drain = [&]() {
    for (;;) {
      const int got = avcodec_receive_frame(in.codec_, decoded.get());
      if (got == AVERROR(EAGAIN) || got == AVERROR_EOF) return;
      Check(got, "avcodec_receive_frame", path);
      const int w = out_width > 0 ? out_width : decoded->width;
      const int h = out_height > 0 ? out_height : decoded->height;
      sws = sws_getCachedContext(sws, decoded->width, decoded->height,
                                 static_cast<AVPixelFormat>(decoded->format), w, h,
                                 AV_PIX_FMT_RGB24, SWS_AREA, nullptr, nullptr, nullptr);
      if (sws == nullptr) throw std::runtime_error(path + ": sws_getCachedContext failed");
      if (rgb.width != w || rgb.height != h) rgb = RgbImage(w, h);
      uint8_t* const planes[1] = {rgb.pixels.data()};
      const int strides[1] = {3 * w};
      sws_scale(sws, decoded->data, decoded->linesize, 0, decoded->height, planes, strides);
      av_frame_unref(decoded.get());
      frame(count++, rgb);
    }
  };
  try {
    for (;;) {
      const int read = av_read_frame(in.format_, packet.get());
      if (read == AVERROR_EOF) break;
      Check(read, "av_read_frame", path);
      if (packet->stream_index == in.stream_index_) {
        const int sent = avcodec_send_packet(in.codec_, packet.get());
        av_packet_unref(packet.get());
        Check(sent, "avcodec_send_packet", path);
        drain();
      } else {
        av_packet_unref(packet.get());
      }
    }
    Check(avcodec_send_packet(in.codec_, nullptr), "avcodec_send_packet (flush)", path);
    drain();
  } catch (...) {
    sws_freeContext(sws);
    throw;
  }
  sws_freeContext(sws);
  return count;
}

}  // namespace bdrl::review
