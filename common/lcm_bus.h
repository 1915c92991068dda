// LcmBus: the project's one LCM wrapper (Drake's DrakeLcm in miniature). Only lcm_bus.cc
// includes lcm.h. Typed Publish/Subscribe encode and decode the generated types; received bytes
// are validated against the type's layout first (lcmtypes/lcm_validate.h), and a message that
// fails goes to an error callback and is counted, never thrown through LCM's C frames.
// With a key (UseKeyFile, or the file $BDRL_KEY_FILE names when the bus is made) every sent
// message carries a tag trailer (common/message_tag.h) and every received one must carry a valid
// tag: a message that fails is dropped before any handler sees it and counted in bad_tag().
// Without a key nothing is tagged or checked, and tagged messages pass validation as well.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "lcmtypes/lcm_validate.h"

namespace bdrl {

// The URL when neither the caller nor LCM_DEFAULT_URL gives one: loopback-only (ttl=0) with a
// receive buffer large enough for fragmented messages (losing one fragment drops the message).
inline constexpr const char* kDefaultLcmUrl =
    "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304";

class MessageTagger;

class LcmBus {
 public:
  using RawHandler = std::function<void(const std::string& channel, const void* data, int size)>;

  // url "" means LCM_DEFAULT_URL, then kDefaultLcmUrl. Throws std::runtime_error with the fix
  // when the multicast route is missing or the self-test fails (fileno < 0), or when
  // $BDRL_KEY_FILE is set and names no usable key file.
  explicit LcmBus(const std::string& url = "");
  ~LcmBus();
  LcmBus(const LcmBus&) = delete;
  LcmBus& operator=(const LcmBus&) = delete;

  const std::string& url() const;
  int fileno() const;

  // Tags what this bus sends and requires valid tags on what it receives from now on. Throws
  // std::runtime_error as ReadKeyFile.
  void UseKeyFile(const std::string& path);
  void UseKey(const std::vector<uint8_t>& key);
  bool tagged() const { return tagger_ != nullptr; }
  // Received messages dropped for a missing or wrong tag (only with a key).
  int64_t bad_tag() const { return bad_tag_; }

  // Throws std::runtime_error if the channel is invalid or the send fails.
  void PublishRaw(const std::string& channel, const void* data, int size);

  template <typename Msg>
  void Publish(const std::string& channel, const Msg& msg) {
    const int size = msg.getEncodedSize();
    std::vector<uint8_t>& buffer = publish_buffer_;
    // Room for the tag trailer, so a tagged message is never copied.
    buffer.resize(static_cast<size_t>(size) + lcm_wire::kTagTrailerBytes);
    if (msg.encode(buffer.data(), 0, size) != size) {
      throw std::runtime_error(std::string("LcmBus: cannot encode ") + Msg::getTypeName() +
                               " for " + channel);
    }
    PublishInPlace(channel, buffer.data(), size);
  }

  // `channel` is an LCM regex (anchored). queue_capacity 1 keeps only the newest message.
  // Returns an id for Unsubscribe. With a key the handler gets the whole verified message, tag
  // trailer included, so a recorder keeps the wire's bytes (DecodeLcm accepts the trailer).
  int SubscribeRaw(const std::string& channel, RawHandler handler, int queue_capacity = 30);

  // on_error(channel, reason) is called for a message that fails validation as Msg (reason
  // "<type> fails validation: <what>"); the handler never sees it. Counted in rejected().
  template <typename Msg>
  int Subscribe(
      const std::string& channel,
      std::function<void(const std::string& channel, const Msg& msg)> handler,
      std::function<void(const std::string& channel, const std::string& reason)> on_error = nullptr,
      int queue_capacity = 30) {
    auto decoded = std::make_shared<Msg>();
    return SubscribeRaw(
        channel,
        [this, decoded, handler = std::move(handler), on_error = std::move(on_error)](
            const std::string& ch, const void* data, int size) {
          const LcmCheck check = DecodeLcm(data, static_cast<size_t>(size), decoded.get());
          if (!check.ok()) {
            ++rejected_;
            if (on_error) {
              on_error(ch,
                       std::string(Msg::getTypeName()) + " fails validation: " + check.Describe());
            }
            return;
          }
          handler(ch, *decoded);
        },
        queue_capacity);
  }

  // Never call from inside a handler: LCM 1.3.1 can overrun buffers or crash.
  void Unsubscribe(int id);

  // Waits up to timeout_ms for traffic, then drains every queued message (handleTimeout(0)).
  // Survives EINTR (returns early so the caller can check its stop flag). Returns the number of
  // messages handled. Exceptions thrown by handlers are caught and counted (handler_errors()).
  int Handle(int timeout_ms);

  int64_t handler_errors() const { return handler_errors_; }
  // Messages of typed subscriptions dropped because they failed validation.
  int64_t rejected() const { return rejected_; }
  const std::string& last_handler_error() const { return last_handler_error_; }

 private:
  // Sends data[0, size), tagging it first when keyed: data must have room for the trailer.
  void PublishInPlace(const std::string& channel, uint8_t* data, int size);
  void Send(const std::string& channel, const void* data, unsigned int size);

  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::unique_ptr<MessageTagger> tagger_;
  std::vector<uint8_t> publish_buffer_, raw_buffer_;
  int64_t bad_tag_ = 0;
  int64_t handler_errors_ = 0;
  int64_t rejected_ = 0;
  std::string last_handler_error_;
};

// The URL an LcmBus("") would use.
std::string ResolveLcmUrl(const std::string& url);

}  // namespace bdrl
