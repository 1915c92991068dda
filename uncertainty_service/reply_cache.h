// ReplyCache: the last `capacity` replies, so that a retransmitted request (same run and seq)
// gets the reply it was given the first time instead of a second answer with other dropout
// masks and MCMC draws. Not thread-safe: the owner serialises access (UncertaintyServer's
// serving lock).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bdrl/uncertainty_reply_t.hpp"

namespace bdrl::uncertainty {

class ReplyCache {
 public:
  /// @throws std::invalid_argument on capacity < 1.
  explicit ReplyCache(int capacity);

  /// The kept reply to request (run_id, seq), or null.
  const uncertainty_reply_t* Find(int64_t seq, const std::string& run_id) const;
  /// The slot for the next reply: the oldest one, overwritten (the caller fills in its seq and
  /// run_id). Valid until the next Claim.
  uncertainty_reply_t* Claim();
  int capacity() const { return static_cast<int>(replies_.size()); }

 private:
  std::vector<uncertainty_reply_t> replies_;
  std::vector<bool> valid_;
  size_t next_ = 0;  // the oldest slot: ring order
};

}  // namespace bdrl::uncertainty
