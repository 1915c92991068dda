// ServiceCounters: UncertaintyServer's counters and the run id it last saw, shared by the
// serving and training threads under a lock of their own (held only for the update or copy,
// never while taking another lock).
#pragma once

#include <cstdint>
#include <mutex>
#include <string>

#include "common/counters.h"

namespace bdrl::uncertainty {

class ServiceCounters {
 public:
  int Register(const std::string& name) {
    std::lock_guard<std::mutex> lock(mutex_);
    return counters_.Register(name);
  }
  void Add(int index, int64_t amount = 1) {
    std::lock_guard<std::mutex> lock(mutex_);
    counters_.Add(index, amount);
  }
  /// A copy: the counters change on both threads.
  CounterSet Snapshot() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return counters_;
  }
  void SetRunId(const std::string& run_id) {
    std::lock_guard<std::mutex> lock(mutex_);
    run_id_ = run_id;
  }
  std::string run_id() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return run_id_;
  }

 private:
  mutable std::mutex mutex_;
  CounterSet counters_;
  std::string run_id_;  // of the last request or episode accepted
};

}  // namespace bdrl::uncertainty
