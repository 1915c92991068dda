#include "common/counters.h"

#include <algorithm>

namespace bdrl {

int CounterSet::Register(const std::string& name) {
  auto it = std::find(names_.begin(), names_.end(), name);
  if (it != names_.end()) return static_cast<int>(it - names_.begin());
  names_.push_back(name);
  values_.push_back(0);
  return static_cast<int>(names_.size() - 1);
}

void CounterSet::Add(const std::string& name, int64_t amount) { Add(Register(name), amount); }

int64_t CounterSet::Get(const std::string& name) const {
  auto it = std::find(names_.begin(), names_.end(), name);
  return it == names_.end() ? 0 : values_[static_cast<size_t>(it - names_.begin())];
}

}  // namespace bdrl
