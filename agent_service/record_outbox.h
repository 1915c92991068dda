// RecordOutbox: the records (episode summaries, evaluation results) the agent has published and
// bdrl-logger has not yet acknowledged, with no LCM. A record stays until an acknowledgement
// (record_ack_t) of the agent's timeline covers its number; an acknowledgement that shows a gap
// is answered by re-sending the records it lacks, so nothing is sent into the void while no
// logger is listening (a stopped or dead one sends no acknowledgements) and a logger that comes
// back catches up at once. The shell publishes, and locks around every call.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

namespace bdrl::agent {

struct RecordOutboxOptions {
  double resend_after_s = 1.0;  // a record is re-sent at most this often (the ack's round trip)
  size_t max_burst = 256;       // records re-sent per acknowledgement
  size_t capacity = 100000;     // unacknowledged records kept; beyond, the oldest are dropped
};

class RecordOutbox {
 public:
  struct Message {
    int64_t record = 0;
    std::string channel;
    std::vector<uint8_t> bytes;  // the encoded message, re-sent as it was first sent
    double sent_s = 0.0;         // last (re)send, monotonic seconds
  };

  explicit RecordOutbox(int64_t timeline, RecordOutboxOptions options = {});

  // A record just published (numbers increase). Drops the oldest one when full (counted).
  void Add(int64_t record, std::string channel, std::vector<uint8_t> bytes, double now_s);
  // An acknowledgement from the logger: every record of `timeline` below `next_record` is held
  // (only acknowledgements of this outbox's timeline remove records). Returns the records to
  // re-send now: those the logger still lacks that were not sent within resend_after_s.
  std::vector<Message> OnAck(int64_t timeline, int64_t next_record, double now_s);

  size_t pending() const { return messages_.size(); }
  bool heard() const { return heard_; }  // some acknowledgement has come
  int64_t published() const { return published_; }
  int64_t acknowledged() const { return acknowledged_; }
  int64_t resent() const { return resent_; }
  int64_t dropped() const { return dropped_; }
  // The unacknowledged record numbers, e.g. "100-149, 152" ("" when none).
  std::string DescribePending() const;

 private:
  int64_t timeline_;
  RecordOutboxOptions options_;
  std::deque<Message> messages_;  // in record order
  bool heard_ = false;
  int64_t published_ = 0, acknowledged_ = 0, resent_ = 0, dropped_ = 0;
};

}  // namespace bdrl::agent
