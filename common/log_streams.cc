#include "common/log_streams.h"

#include <spdlog/sinks/sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <memory>
#include <string>

namespace bdrl {
namespace {

class SplitSink : public spdlog::sinks::sink {
 public:
  SplitSink()
      : out_(std::make_shared<spdlog::sinks::stdout_color_sink_mt>()),
        err_(std::make_shared<spdlog::sinks::stderr_color_sink_mt>()) {}
  void log(const spdlog::details::log_msg& msg) override {
    (msg.level >= spdlog::level::warn ? err_ : out_)->log(msg);
  }
  void flush() override {
    out_->flush();
    err_->flush();
  }
  void set_pattern(const std::string& pattern) override {
    out_->set_pattern(pattern);
    err_->set_pattern(pattern);
  }
  void set_formatter(std::unique_ptr<spdlog::formatter> formatter) override {
    err_->set_formatter(formatter->clone());
    out_->set_formatter(std::move(formatter));
  }

 private:
  std::shared_ptr<spdlog::sinks::sink> out_, err_;
};

}  // namespace

void SplitLogStreams() {
  spdlog::set_default_logger(std::make_shared<spdlog::logger>("", std::make_shared<SplitSink>()));
}

}  // namespace bdrl
