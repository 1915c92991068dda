#include "common/lcm_bus.h"

#include <lcm/lcm.h>
#include <poll.h>
#include <spdlog/spdlog.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <list>

#include "common/clock.h"
#include "common/message_tag.h"

namespace bdrl {

struct LcmBus::Impl {
  struct Subscription {
    LcmBus* bus;
    int id;
    RawHandler handler;
    lcm_subscription_t* handle = nullptr;
    std::string channel;  // reused: names over 15 characters would allocate per message
  };
  lcm_t* lcm = nullptr;
  std::string url;
  int fd = -1;
  std::list<Subscription> subscriptions;  // stable addresses for the C callbacks
  int next_id = 0;
  double bad_tag_logged_s = -1e300;
  int64_t bad_tag_at_log = 0;
  // One lcm_handle dispatches one message to every matching subscription: verify it once.
  const void* verified = nullptr;
  bool verified_ok = false;

  // False (counted, and logged at most every 10 s) when a keyed bus gets a message without a
  // valid tag.
  static bool Authentic(Subscription* sub, const lcm_recv_buf_t* rbuf) {
    LcmBus* bus = sub->bus;
    if (bus->tagger_ == nullptr) return true;
    Impl& impl = *bus->impl_;
    if (impl.verified == rbuf) return impl.verified_ok;
    impl.verified = rbuf;
    impl.verified_ok = false;
    const MessageTagger::Verdict verdict =
        bus->tagger_->Verify(sub->channel, rbuf->data, rbuf->data_size);
    if (verdict == MessageTagger::Verdict::kOk) return impl.verified_ok = true;
    ++bus->bad_tag_;
    const double now = MonotonicSeconds();
    if (now - impl.bad_tag_logged_s >= 10.0) {
      spdlog::warn(
          "dropped {} message(s) without a valid tag since the last report (now: {} on {})",
          bus->bad_tag_ - impl.bad_tag_at_log,
          verdict == MessageTagger::Verdict::kUntagged ? "untagged" : "wrong tag", sub->channel);
      impl.bad_tag_logged_s = now;
      impl.bad_tag_at_log = bus->bad_tag_;
    }
    return false;
  }

  static void Dispatch(const lcm_recv_buf_t* rbuf, const char* channel, void* user) {
    auto* sub = static_cast<Subscription*>(user);
    // Handlers are called through LCM's C frames: never let an exception escape.
    try {
      sub->channel.assign(channel);
      // liblcm's own start-up probe (udpm): untagged by design and no message of a run, so a
      // keyed bus drops it without counting it as a forgery.
      if (sub->bus->tagger_ != nullptr && sub->channel == lcm_wire::kSelfTestChannel) return;
      if (!Authentic(sub, rbuf)) return;
      sub->handler(sub->channel, rbuf->data, static_cast<int>(rbuf->data_size));
    } catch (const std::exception& e) {
      sub->bus->handler_errors_++;
      sub->bus->last_handler_error_ = std::string(channel) + ": " + e.what();
    } catch (...) {
      sub->bus->handler_errors_++;
      sub->bus->last_handler_error_ = std::string(channel) + ": unknown exception";
    }
  }
};

std::string ResolveLcmUrl(const std::string& url) {
  if (!url.empty()) return url;
  const char* env = std::getenv("LCM_DEFAULT_URL");
  if (env != nullptr && env[0] != '\0') return env;
  return kDefaultLcmUrl;
}

LcmBus::LcmBus(const std::string& url) : impl_(std::make_unique<Impl>()) {
  impl_->url = ResolveLcmUrl(url);
  impl_->lcm = lcm_create(impl_->url.c_str());
  if (impl_->lcm == nullptr) {
    throw std::runtime_error(
        "LCM could not start on '" + impl_->url +
        "'. For udpm:// a multicast route is required; on a host without a network run\n"
        "  sudo ip link set lo multicast on && sudo ip route add 224.0.0.0/4 dev lo\n"
        "or use a network namespace (tests/netns_run.sh).");
  }
  // The self-test runs lazily; force it now so a broken route fails here, not later (Drake).
  impl_->fd = lcm_get_fileno(impl_->lcm);
  if (impl_->fd < 0) {
    lcm_destroy(impl_->lcm);
    impl_->lcm = nullptr;
    throw std::runtime_error("LCM self-test failed on '" + impl_->url +
                             "': multicast packets do not come back. Check the route to "
                             "224.0.0.0/4 and firewall rules.");
  }
  const char* key_file = std::getenv(kKeyFileEnv);
  if (key_file != nullptr && key_file[0] != '\0') UseKeyFile(key_file);
}

void LcmBus::UseKeyFile(const std::string& path) { UseKey(ReadKeyFile(path)); }

void LcmBus::UseKey(const std::vector<uint8_t>& key) {
  tagger_ = std::make_unique<MessageTagger>(key);
}

LcmBus::~LcmBus() {
  if (impl_->lcm == nullptr) return;
  for (auto& sub : impl_->subscriptions) lcm_unsubscribe(impl_->lcm, sub.handle);
  lcm_destroy(impl_->lcm);
}

const std::string& LcmBus::url() const { return impl_->url; }
int LcmBus::fileno() const { return impl_->fd; }

void LcmBus::PublishRaw(const std::string& channel, const void* data, int size) {
  if (tagger_ == nullptr) {
    Send(channel, data, static_cast<unsigned int>(size));
    return;
  }
  raw_buffer_.resize(static_cast<size_t>(size) + lcm_wire::kTagTrailerBytes);
  std::memcpy(raw_buffer_.data(), data, static_cast<size_t>(size));
  PublishInPlace(channel, raw_buffer_.data(), size);
}

void LcmBus::PublishInPlace(const std::string& channel, uint8_t* data, int size) {
  unsigned int length = static_cast<unsigned int>(size);
  if (tagger_ != nullptr) {
    tagger_->AppendTrailer(channel, data, static_cast<size_t>(size));
    length += static_cast<unsigned int>(lcm_wire::kTagTrailerBytes);
  }
  Send(channel, data, length);
}

void LcmBus::Send(const std::string& channel, const void* data, unsigned int size) {
  if (channel.empty() || channel.size() > 63) {
    throw std::runtime_error("LcmBus: invalid channel name '" + channel + "'");
  }
  if (lcm_publish(impl_->lcm, channel.c_str(), data, size) != 0) {
    throw std::runtime_error("LcmBus: publish on " + channel + " failed: " + std::strerror(errno));
  }
}

int LcmBus::SubscribeRaw(const std::string& channel, RawHandler handler, int queue_capacity) {
  impl_->subscriptions.push_back({this, impl_->next_id++, std::move(handler), nullptr, {}});
  Impl::Subscription& sub = impl_->subscriptions.back();
  sub.handle = lcm_subscribe(impl_->lcm, channel.c_str(), &Impl::Dispatch, &sub);
  if (sub.handle == nullptr) {
    impl_->subscriptions.pop_back();
    throw std::runtime_error("LcmBus: cannot subscribe to '" + channel + "'");
  }
  lcm_subscription_set_queue_capacity(sub.handle, queue_capacity);
  return sub.id;
}

void LcmBus::Unsubscribe(int id) {
  for (auto it = impl_->subscriptions.begin(); it != impl_->subscriptions.end(); ++it) {
    if (it->id != id) continue;
    lcm_unsubscribe(impl_->lcm, it->handle);
    impl_->subscriptions.erase(it);
    return;
  }
}

int LcmBus::Handle(int timeout_ms) {
  pollfd pfd{impl_->fd, POLLIN, 0};
  const int ready = poll(&pfd, 1, timeout_ms);
  if (ready < 0) {
    if (errno == EINTR) return 0;  // a signal (SIGWINCH, SIGINT): let the caller look
    throw std::runtime_error(std::string("LcmBus: poll failed: ") + std::strerror(errno));
  }
  if (ready == 0) return 0;
  int handled = 0;
  // Drain the queue. A readable fileno means a whole message is queued (udpm's receive
  // thread writes its notify pipe per complete message), so lcm_handle does not block; then
  // poll(0) asks whether another is queued. One syscall per check instead of
  // lcm_handle_timeout(0)'s select plus its own, which the lockstep pays on every step.
  while (true) {
    impl_->verified = nullptr;
    if (lcm_handle(impl_->lcm) != 0) break;
    ++handled;
    pfd.revents = 0;
    int more = 0;
    do {
      more = poll(&pfd, 1, 0);
    } while (more < 0 && errno == EINTR);
    if (more <= 0) break;
  }
  return handled;
}

}  // namespace bdrl
