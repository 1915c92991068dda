#include "common/lcm_log.h"

#include <lcm/eventlog.h>

#include <stdexcept>
#include <utility>

namespace bdrl {

std::vector<LcmLogEntry> ReadLogWithLcm(const std::string& path) {
  lcm_eventlog_t* log = lcm_eventlog_create(path.c_str(), "r");
  if (log == nullptr) throw std::runtime_error("cannot open LCM log '" + path + "'");
  std::vector<LcmLogEntry> entries;
  while (lcm_eventlog_event_t* event = lcm_eventlog_read_next_event(log)) {
    LcmLogEntry entry;
    entry.event_number = event->eventnum;
    entry.timestamp_us = event->timestamp;
    entry.channel.assign(event->channel, static_cast<size_t>(event->channellen));
    const auto* bytes = static_cast<const uint8_t*>(event->data);
    entry.data.assign(bytes, bytes + event->datalen);
    entries.push_back(std::move(entry));
    lcm_eventlog_free_event(event);
  }
  lcm_eventlog_destroy(log);
  return entries;
}

}  // namespace bdrl
