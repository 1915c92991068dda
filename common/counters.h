// Named monotonic counters, in insertion order, as the heartbeat reports them.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace bdrl {

class CounterSet {
 public:
  // Registers `name` (once) and returns its index for fast increments.
  int Register(const std::string& name);
  void Add(int index, int64_t amount = 1) { values_[static_cast<size_t>(index)] += amount; }
  // Increments by name, registering on first use (for rare events).
  void Add(const std::string& name, int64_t amount = 1);
  int64_t Get(const std::string& name) const;  // 0 when unknown
  int64_t Get(int index) const { return values_[static_cast<size_t>(index)]; }
  const std::vector<std::string>& names() const { return names_; }
  const std::vector<int64_t>& values() const { return values_; }

 private:
  std::vector<std::string> names_;
  std::vector<int64_t> values_;
};

}  // namespace bdrl
