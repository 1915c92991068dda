#include "uncertainty_service/reply_cache.h"

#include <stdexcept>

namespace bdrl::uncertainty {

ReplyCache::ReplyCache(int capacity) {
  if (capacity < 1) throw std::invalid_argument("ReplyCache: capacity must be >= 1");
  replies_.resize(static_cast<size_t>(capacity));
  valid_.assign(replies_.size(), false);
}

const uncertainty_reply_t* ReplyCache::Find(int64_t seq, const std::string& run_id) const {
  for (size_t i = 0; i < replies_.size(); ++i) {
    if (valid_[i] && replies_[i].seq == seq && replies_[i].run_id == run_id) return &replies_[i];
  }
  return nullptr;
}

uncertainty_reply_t* ReplyCache::Claim() {
  uncertainty_reply_t* slot = &replies_[next_];
  valid_[next_] = true;
  next_ = (next_ + 1) % replies_.size();
  return slot;
}

}  // namespace bdrl::uncertainty
