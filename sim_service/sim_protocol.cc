#include "sim_service/sim_protocol.h"

#include <cstdint>

#include "bdrl/sim_batch_command_t.hpp"
#include "bdrl/sim_batch_observation_t.hpp"
#include "bdrl/sim_command_t.hpp"
#include "lcmtypes/lcm_validate.h"

namespace bdrl::sim {
namespace {

// Walks LCM's big-endian encoding; every read checks the bytes left, and a failure sticks.
class WireReader {
 public:
  WireReader(const void* data, int size) : bytes_(static_cast<const uint8_t*>(data)), size_(size) {}

  bool ok() const { return ok_; }
  int left() const { return size_ - pos_; }
  // Nothing left, or exactly a message-tag trailer.
  bool AtEnd() const {
    return ok_ &&
           (left() == 0 || lcm_wire::IsTagTrailer(bytes_ + pos_, static_cast<size_t>(left())));
  }

  void Skip(int64_t count) {
    if (!ok_ || count < 0 || count > left()) {
      ok_ = false;
      return;
    }
    pos_ += static_cast<int>(count);
  }
  int64_t Read(int count) {
    if (!ok_ || count > left()) {
      ok_ = false;
      return 0;
    }
    uint64_t value = 0;
    for (int i = 0; i < count; ++i) value = (value << 8) | bytes_[pos_ + i];
    pos_ += count;
    return count == 4 ? static_cast<int32_t>(static_cast<uint32_t>(value))
                      : static_cast<int64_t>(value);
  }
  bool HashIs(int64_t hash) { return Read(8) == hash && ok_; }
  // string: int32 length including the NUL, then the bytes; the decoder needs length >= 1.
  void SkipString() {
    const int64_t length = Read(4);
    if (length < 1) ok_ = false;
    Skip(length);
  }

 private:
  const uint8_t* bytes_;
  int size_;
  int pos_ = 0;
  bool ok_ = true;
};

// sim_command_t without its fingerprint, field by field as lcm-gen encodes it. A field added to
// the type changes its fingerprint (tests/lcmtypes) and must be added here too: the encoded
// batches of tests/sim_service/sim_protocol_test.cc then fail the exact-length check.
void SkipCommand(WireReader& in) {
  in.Skip(8);                          // utime
  in.SkipString();                     // run_id
  in.Skip(8 + 4 + 1 + 8 + 1 + 8 + 1);  // seq, env_id, command, seed, record, episode, grasped
  in.Skip(4 + 4);                      // evaluation, eval_episode
  in.SkipString();                     // algorithm
  in.Skip(1);                          // bayes
  in.Skip(8 * in.Read(4));             // action[action_dim]; a negative action_dim fails here
  in.Skip(3 * 4 + 1);                  // u_model, u_aleatoric, u_reward, source
}

}  // namespace

WireStatus CheckCommandWire(const void* data, int size) {
  if (size > kMaxMessageBytes) return WireStatus::kOversized;
  WireReader in(data, size);
  if (!in.HashIs(sim_command_t::getHash())) return WireStatus::kWrongType;
  SkipCommand(in);
  return in.ok() ? WireStatus::kOk : WireStatus::kMalformed;
}

WireStatus CheckBatchCommandWire(const void* data, int size) {
  if (size > kMaxMessageBytes) return WireStatus::kOversized;
  WireReader in(data, size);
  if (!in.HashIs(sim_batch_command_t::getHash())) return WireStatus::kWrongType;
  in.Skip(8);       // utime
  in.SkipString();  // run_id
  const int64_t count = in.Read(4);
  if (!in.ok() || count < 1 || count > kMaxBatchCommands) return WireStatus::kMalformed;
  for (int64_t i = 0; i < count; ++i) SkipCommand(in);
  return in.AtEnd() ? WireStatus::kOk : WireStatus::kMalformed;
}

int PeekBatchObservationCount(const void* data, int size) {
  WireReader in(data, size);
  if (!in.HashIs(sim_batch_observation_t::getHash())) return -1;
  in.Skip(8);       // utime
  in.SkipString();  // run_id
  const int64_t count = in.Read(4);
  return in.ok() && count >= 0 ? static_cast<int>(count) : -1;
}

}  // namespace bdrl::sim
