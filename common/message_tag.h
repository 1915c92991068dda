// Message tags: HMAC-SHA256 with a per-run key over every LCM message of a run, sent as a
// trailer after the LCM payload (lcm_wire::kTagTrailerBytes: the magic "BDT1", then the 32-byte
// tag). lcm-gen decoders ignore trailing bytes, so lcm-spy, lcm-logger and lcm-logplayer still
// read tagged messages; ValidateLcm accepts exactly this trailer and nothing else. The tag covers
// the channel name and the payload, so a genuine message replayed on another channel fails.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "lcmtypes/lcm_validate.h"

namespace bdrl {

// The environment variable naming the run's key file (bdrl-launch sets it for its children).
inline constexpr const char* kKeyFileEnv = "BDRL_KEY_FILE";
inline constexpr size_t kRunKeyBytes = 32;

class MessageTagger {
 public:
  // Throws std::invalid_argument for an empty key, std::runtime_error when OpenSSL fails.
  explicit MessageTagger(const std::vector<uint8_t>& key);
  ~MessageTagger();
  MessageTagger(const MessageTagger&) = delete;
  MessageTagger& operator=(const MessageTagger&) = delete;

  // HMAC-SHA256 of bytes[0, size) into out[0, kTagBytes): the primitive (RFC 4231's vectors).
  void Hmac(const void* bytes, size_t size, uint8_t* out);
  // The tag of (channel, payload): the HMAC of channel, a NUL, payload; into out[0, kTagBytes).
  void Tag(const std::string& channel, const void* payload, size_t size, uint8_t* out);
  // Writes the trailer (magic and tag) of payload[0, size) at payload + size, which must have
  // room for lcm_wire::kTagTrailerBytes more.
  void AppendTrailer(const std::string& channel, uint8_t* payload, size_t size);

  enum class Verdict { kOk, kUntagged, kWrongTag };
  // Checks a received message that should end in a trailer; the tag is compared in constant
  // time.
  Verdict Verify(const std::string& channel, const void* data, size_t size);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Reads a key file: exactly kRunKeyBytes bytes, not readable or writable by group or others.
// Throws std::runtime_error naming the problem.
std::vector<uint8_t> ReadKeyFile(const std::string& path);
// Writes a new random key (getrandom) to `path` with mode 0600, replacing any file there
// through a rename. Throws std::runtime_error.
void CreateKeyFile(const std::string& path);

}  // namespace bdrl
