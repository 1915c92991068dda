// Validation of received LCM bytes against their type's wire layout, before lcm-gen's decoder
// sees them. The generated decoders trust the lengths in the bytes: a string length of
// INT32_MIN makes one copy 2 GiB from a small buffer, an array count of 2^28 makes one
// allocate gigabytes. ValidateLcm walks the encoding once (no allocation) with the per-type
// walkers that lcmtypes/gen_lcm_layouts.py generates from the .lcm files, and DecodeLcm decodes
// only what passed. Every place that decodes received bytes goes through DecodeLcm.
//
// A message passes when: its size is at most its type's cap (kMaxLcmMessageBytes, or the type's
// MAX_ENCODED_BYTES constant where it declares one); its fingerprint is the
// type's hash; every string length is in [1, bytes left] and the string ends in its only NUL;
// every variable dimension is in [0, the struct's MAX_<DIM> constant] and its array fits in
// the bytes left; nested structs pass the same checks; and the walk ends on the last byte, or
// is followed by exactly one message-tag trailer (common/message_tag.h; any other trailing bytes
// are rejected: every bdrl publisher sends getEncodedSize() bytes and at most that trailer).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

#define BDRL_LCM_WIRE_READER 1

namespace bdrl {

// No bdrl message but policy_snapshot_t (its own MAX_ENCODED_BYTES, 4 MiB) comes near this:
// the largest others are about 64 KB (docs/messages.md), and their maxima keep them well below.
inline constexpr size_t kMaxLcmMessageBytes = size_t{1} << 20;

// The outcome of a validation: ok(), or the first problem found.
struct LcmCheck {
  const char* field = nullptr;    // "type.member" (or the type) where it failed
  const char* problem = nullptr;  // nullptr when the message passed
  int64_t value = 0;              // the offending length or count
  int64_t limit = 0;              // what it was checked against
  size_t offset = 0;              // byte offset of the failing read
  size_t payload = 0;             // passed: the bytes before a tag trailer (all without one)

  bool ok() const { return problem == nullptr; }
  // "uncertainty_request_t.run_id: string length -2147483648 outside [1, 60] (byte 16)".
  // Allocates, so only on the error path.
  std::string Describe() const {
    if (ok()) return "valid";
    return std::string(field) + ": " + problem + " " + std::to_string(value) + " (limit " +
           std::to_string(limit) + ", byte " + std::to_string(offset) + ")";
  }
};

namespace lcm_wire {

// The channel liblcm's udpm provider sends its start-up self-test on: no message of a run,
// untagged by design.
inline constexpr const char* kSelfTestChannel = "LCM_SELF_TEST";

// The trailer a tagged message ends in: the magic, then the HMAC-SHA256 tag. The magic lets a
// reader without the key tell a tagged message from a payload with stray trailing bytes.
inline constexpr uint8_t kTagMagic[4] = {'B', 'D', 'T', '1'};
inline constexpr size_t kTagBytes = 32;
inline constexpr size_t kTagTrailerBytes = sizeof(kTagMagic) + kTagBytes;

// True when the `left` bytes at `bytes` are exactly one tag trailer (the tag itself unchecked).
inline bool IsTagTrailer(const uint8_t* bytes, size_t left) {
  if (left != kTagTrailerBytes) return false;
  for (size_t i = 0; i < sizeof(kTagMagic); ++i) {
    if (bytes[i] != kTagMagic[i]) return false;
  }
  return true;
}

// The big-endian fingerprint in the first 8 bytes, or 0 when there are fewer.
inline uint64_t PeekFingerprint(const void* data, size_t size) {
  if (size < 8) return 0;
  const auto* bytes = static_cast<const uint8_t*>(data);
  uint64_t value = 0;
  for (size_t i = 0; i < 8; ++i) value = (value << 8) | bytes[i];
  return value;
}

// What a Reader reads, for tests that patch every length and count of a message.
enum class FieldKind { kStringLength, kCount };
struct FieldTracer {
  virtual ~FieldTracer() = default;
  virtual void OnField(FieldKind kind, size_t offset, size_t bytes, int64_t max) = 0;
};

// A cursor over LCM's big-endian encoding. Every read checks the bytes left; the first failure
// is recorded and the walkers stop at it.
class Reader {
 public:
  Reader(const void* data, size_t size, FieldTracer* tracer = nullptr)
      : bytes_(static_cast<const uint8_t*>(data)), size_(size), tracer_(tracer) {}

  size_t left() const { return size_ - pos_; }
  size_t position() const { return pos_; }
  const LcmCheck& check() const { return check_; }

  bool Fail(const char* field, const char* problem, int64_t value, int64_t limit) {
    if (check_.ok()) check_ = LcmCheck{field, problem, value, limit, pos_, 0};
    return false;
  }
  LcmCheck Failure(const char* field, const char* problem, int64_t value, int64_t limit) {
    Fail(field, problem, value, limit);
    return check_;
  }

  bool Skip(const char* field, size_t bytes) {
    if (bytes > left()) return Fail(field, "truncated: needs bytes", Signed(bytes), Left());
    pos_ += bytes;
    return true;
  }

  // A signed big-endian integer of 1, 2, 4 or 8 bytes.
  bool Integer(const char* field, size_t bytes, int64_t* value) {
    if (bytes > left()) return Fail(field, "truncated: needs bytes", Signed(bytes), Left());
    uint64_t raw = 0;
    for (size_t i = 0; i < bytes; ++i) raw = (raw << 8) | bytes_[pos_ + i];
    const unsigned shift = static_cast<unsigned>(64 - 8 * bytes);
    // Sign-extend through the top bits; the shifts are on unsigned values.
    const uint64_t extended = (raw << shift);
    *value = static_cast<int64_t>(extended) >> shift;
    pos_ += bytes;
    return true;
  }

  // An array dimension: in [0, max].
  bool Count(const char* field, size_t bytes, int64_t max, int64_t* value) {
    if (tracer_ != nullptr) tracer_->OnField(FieldKind::kCount, pos_, bytes, max);
    const size_t at = pos_;
    if (!Integer(field, bytes, value)) return false;
    if (*value < 0 || *value > max) {
      pos_ = at;
      return Fail(field, "count outside [0, max]", *value, max);
    }
    return true;
  }

  // int32 length including the NUL, the bytes, the NUL.
  bool String(const char* field) {
    if (tracer_ != nullptr) tracer_->OnField(FieldKind::kStringLength, pos_, 4, 0);
    const size_t at = pos_;
    int64_t length = 0;
    if (!Integer(field, 4, &length)) return false;
    if (length < 1 || static_cast<uint64_t>(length) > left()) {
      const int64_t room = Left();
      pos_ = at;
      return Fail(field, "string length outside [1, bytes left]", length, room);
    }
    if (bytes_[pos_ + static_cast<size_t>(length) - 1] != 0) {
      pos_ = at;
      return Fail(field, "string does not end in NUL, length", length, length);
    }
    // An embedded NUL would decode into a std::string that lcm-gen's encoder cuts at it
    // (strlen) while getEncodedSize counts it: such a string could not be sent on.
    const void* nul = std::memchr(bytes_ + pos_, 0, static_cast<size_t>(length));
    if (nul != bytes_ + pos_ + static_cast<size_t>(length) - 1) {
      const int64_t first = static_cast<const uint8_t*>(nul) - (bytes_ + pos_);
      pos_ = at;
      return Fail(field, "string has a NUL before its end, at", first, length - 1);
    }
    pos_ += static_cast<size_t>(length);
    return true;
  }

  // The element count of dims[0] x ... x dims[n-1], each already range-checked, when
  // count * least_bytes fits in the bytes left (least_bytes >= 1: every element takes some).
  bool Elements(const char* field, size_t least_bytes, const int64_t* dims, size_t n,
                int64_t* count) {
    const uint64_t most = static_cast<uint64_t>(left()) / least_bytes;
    uint64_t total = 1;
    for (size_t i = 0; i < n; ++i) {
      const auto dim = static_cast<uint64_t>(dims[i]);
      // Divide rather than multiply first, so that the product never overflows.
      if (dim != 0 && total > most / dim) {
        return Fail(field, "array larger than the bytes left, dimension", dims[i],
                    static_cast<int64_t>(most / total));
      }
      total *= dim;
    }
    *count = static_cast<int64_t>(total);
    return true;
  }

  // A primitive array: exactly count * element_bytes bytes.
  bool Array(const char* field, size_t element_bytes, const int64_t* dims, size_t n) {
    int64_t count = 0;
    if (!Elements(field, element_bytes, dims, n, &count)) return false;
    pos_ += static_cast<size_t>(count) * element_bytes;
    return true;
  }

  bool Fingerprint(const char* type, uint64_t expected) {
    if (size_ < 8) return Fail(type, "truncated: needs bytes", 8, Left());
    const uint64_t found = PeekFingerprint(bytes_, size_);
    if (found != expected) {
      return Fail(type, "wrong fingerprint", static_cast<int64_t>(found),
                  static_cast<int64_t>(expected));
    }
    pos_ = 8;
    return true;
  }

  // The payload ends here: nothing or exactly one tag trailer may follow.
  bool End(const char* type) {
    payload_ = pos_;
    if (left() == 0 || IsTagTrailer(bytes_ + pos_, left())) return true;
    return Fail(type, "trailing bytes", Left(), 0);
  }
  size_t payload() const { return payload_; }

 private:
  static int64_t Signed(size_t value) { return static_cast<int64_t>(value); }
  int64_t Left() const { return Signed(left()); }

  const uint8_t* bytes_;
  size_t size_;
  size_t pos_ = 0;
  size_t payload_ = 0;
  FieldTracer* tracer_;
  LcmCheck check_;
};

}  // namespace lcm_wire

// Specialised for every bdrl type in the generated bdrl/lcm_layouts.hpp: Walk reads one
// encoded Msg without its fingerprint.
template <typename Msg>
struct LcmLayout;

template <typename Msg>
LcmCheck ValidateLcm(const void* data, size_t size, lcm_wire::FieldTracer* tracer = nullptr) {
  lcm_wire::Reader in(data, size, tracer);
  if (size > LcmLayout<Msg>::kMaxBytes) {
    return in.Failure(Msg::getTypeName(), "message larger than the cap, bytes",
                      static_cast<int64_t>(size), static_cast<int64_t>(LcmLayout<Msg>::kMaxBytes));
  }
  if (in.Fingerprint(Msg::getTypeName(), static_cast<uint64_t>(Msg::getHash())) &&
      LcmLayout<Msg>::Walk(in)) {
    in.End(Msg::getTypeName());
  }
  LcmCheck check = in.check();
  if (check.ok()) check.payload = in.payload();
  return check;
}

// Validates, then decodes into *msg. On failure *msg is untouched by the bytes.
template <typename Msg>
LcmCheck DecodeLcm(const void* data, size_t size, Msg* msg) {
  LcmCheck check = ValidateLcm<Msg>(data, size);
  if (!check.ok()) return check;
  const int used = msg->decode(data, 0, static_cast<int>(check.payload));
  if (used != static_cast<int>(check.payload)) {
    // The walker and lcm-gen disagree: a generator bug, never hostile input alone.
    check = LcmCheck{Msg::getTypeName(),
                     "decoder disagrees with the layout, used",
                     used,
                     static_cast<int64_t>(check.payload),
                     0,
                     0};
  }
  return check;
}

}  // namespace bdrl

#include "bdrl/lcm_layouts.hpp"
