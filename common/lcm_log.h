// LCM's own C event-log reader (lcm_eventlog_*), wrapped so that lcm.h headers stay in common/.
// The project writes and reads logs with logger/event_log.h; this is the reference reader that
// tests and tools use to check that a log is what LCM itself reads.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace bdrl {

struct LcmLogEntry {
  int64_t event_number = 0;
  int64_t timestamp_us = 0;
  std::string channel;
  std::vector<uint8_t> data;
};

// Reads every event LCM's lcm_eventlog_read_next_event returns. Throws std::runtime_error
// when the file cannot be opened.
std::vector<LcmLogEntry> ReadLogWithLcm(const std::string& path);

}  // namespace bdrl
