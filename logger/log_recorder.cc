#include "logger/log_recorder.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <utility>

#include "bdrl/episode_summary_t.hpp"
#include "bdrl/evaluation_result_t.hpp"
#include "bdrl/training_stats_t.hpp"
#include "lcmtypes/lcm_validate.h"
#include "logger/run_filter.h"

namespace bdrl::logger {
namespace {

void MakeDirectory(const std::string& path) {
  if (mkdir(path.c_str(), 0755) != 0 && errno != EEXIST) {
    throw std::runtime_error("cannot create run folder '" + path + "': " + std::strerror(errno));
  }
}

// Decodes `msg` from the bytes; false when they are not exactly one valid Msg.
template <typename Msg>
bool Decode(const void* data, size_t size, Msg* msg) {
  return DecodeLcm(data, size, msg).ok();
}

}  // namespace

LogRecorder::LogRecorder(LogRecorderOptions options) : options_(std::move(options)) {
  if (options_.run_dir.empty()) throw std::runtime_error("LogRecorder: empty run folder");
  MakeDirectory(options_.run_dir);
  log_ = std::make_unique<EventLogWriter>(log_base(), options_.log);
  metrics_ = std::make_unique<MetricsCsv>(options_.run_dir);
  events_ = counters_.Register("events");
  bytes_ = counters_.Register("bytes");
  dropped_ = counters_.Register("dropped");
  filtered_ = counters_.Register("filtered");
  rotations_ = counters_.Register("rotations");
  decode_error_ = counters_.Register("decode_error");
}

void LogRecorder::OnMessage(const std::string& channel, const void* data, size_t size,
                            int64_t receive_utime, double now_s) {
  if (channel == kSelfTestChannel) return;
  switch (MatchRun(options_.run_id, channel, data, size)) {
    case RunMatch::kThisRun:
      break;
    case RunMatch::kOtherRun:
      counters_.Add(filtered_);
      return;
    case RunMatch::kUnreadable:  // a corrupt or hostile bdrl message: not even logged
      counters_.Add(decode_error_);
      return;
  }
  if (!log_->Write(receive_utime, channel, data, size)) counters_.Add(dropped_);
  DecodeMetrics(channel, data, size, now_s);
  SyncCounters();
}

void LogRecorder::DecodeMetrics(const std::string& channel, const void* data, size_t size,
                                double now_s) {
  bool ok = true;
  if (channel == kEpisodeChannel) {
    episode_summary_t episode;
    ok = Decode(data, size, &episode);
    if (ok) {
      metrics_->Add(episode);
      ++episodes_;
      FlushAll(now_s);  // every episode end is on disk
    }
  } else if (channel == kAgentTrainChannel || channel == kBayesTrainChannel) {
    training_stats_t stats;
    ok = Decode(data, size, &stats);
    if (ok) metrics_->Add(channel, stats);
  } else if (channel == kEvalChannel) {
    evaluation_result_t evaluation;
    ok = Decode(data, size, &evaluation);
    if (ok) metrics_->Add(evaluation);
  }
  if (!ok) counters_.Add(decode_error_);
}

void LogRecorder::SyncCounters() {
  counters_.Add(events_, log_->events() - counters_.Get(events_));
  counters_.Add(bytes_, log_->bytes() - counters_.Get(bytes_));
  counters_.Add(rotations_, log_->rotations() - counters_.Get(rotations_));
}

void LogRecorder::FlushAll(double now_s) {
  log_->Flush(now_s);
  metrics_->Flush();
}

void LogRecorder::Tick(double now_s) {
  if (log_->MaybeFlush(now_s)) metrics_->Flush();
}

void LogRecorder::Close(double now_s) { FlushAll(now_s); }

}  // namespace bdrl::logger
