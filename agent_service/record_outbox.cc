#include "agent_service/record_outbox.h"

#include <utility>

namespace bdrl::agent {

RecordOutbox::RecordOutbox(int64_t timeline, RecordOutboxOptions options)
    : timeline_(timeline), options_(options) {}

void RecordOutbox::Add(int64_t record, std::string channel, std::vector<uint8_t> bytes,
                       double now_s) {
  ++published_;
  if (options_.capacity == 0) {
    ++dropped_;
    return;
  }
  if (messages_.size() >= options_.capacity) {
    messages_.pop_front();
    ++dropped_;
  }
  messages_.push_back({record, std::move(channel), std::move(bytes), now_s});
}

std::vector<RecordOutbox::Message> RecordOutbox::OnAck(int64_t timeline, int64_t next_record,
                                                       double now_s) {
  heard_ = true;
  if (timeline == timeline_) {
    while (!messages_.empty() && messages_.front().record < next_record) {
      messages_.pop_front();
      ++acknowledged_;
    }
  }
  // Whatever is left the logger lacks: a gap in this timeline, or a logger that has no record
  // of it yet (a restarted one, or one that missed them all).
  std::vector<Message> resend;
  for (Message& m : messages_) {
    if (resend.size() >= options_.max_burst) break;
    if (now_s - m.sent_s < options_.resend_after_s) continue;
    m.sent_s = now_s;
    resend.push_back(m);
    ++resent_;
  }
  return resend;
}

std::string RecordOutbox::DescribePending() const {
  std::string text;
  for (size_t i = 0; i < messages_.size();) {
    size_t j = i;
    while (j + 1 < messages_.size() && messages_[j + 1].record == messages_[j].record + 1) ++j;
    if (!text.empty()) text += ", ";
    text += std::to_string(messages_[i].record);
    if (j > i) text += "-" + std::to_string(messages_[j].record);
    i = j + 1;
  }
  return text;
}

}  // namespace bdrl::agent
