// One crafted LC03 (fragment) UDP packet must not crash an LCM subscriber. The Debian liblcm
// 1.3.1 bounds check `fragment_offset + frag_size > data_size` wraps in 32 bits, so an offset of
// 0xFFFFFF00 passed it and memcpy wrote 4 GiB past the buffer inside LCM's receive thread;
// scripts/install-deps.sh installs a patched liblcm (docs/lcm.md). A forked subscriber echoes
// every message; after the raw packets it must still be alive and echo plain and fragmented
// messages. Runs inside its own network namespace (tests/netns_run.sh).
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/clock.h"
#include "common/lcm_bus.h"
#include "support/child_process.h"
#include "support/handle_until.h"

namespace bdrl {
namespace {

constexpr const char* kVictim = "BDRL_FRAG_VICTIM";
constexpr const char* kEcho = "BDRL_FRAG_ECHO";

// A forked subscriber that republishes every kVictim message on kEcho. Forked before the parent
// makes any thread (LCM starts its receive thread with the first subscription).
class EchoSubscriber {
 public:
  EchoSubscriber() {
    pid_ = fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) RunChild();
  }
  ~EchoSubscriber() {
    if (pid_ <= 0) return;
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
  EchoSubscriber(const EchoSubscriber&) = delete;
  EchoSubscriber& operator=(const EchoSubscriber&) = delete;

  bool running() {
    if (pid_ <= 0) return false;
    if (waitpid(pid_, &status_, WNOHANG) == pid_) pid_ = -1;
    return pid_ > 0;
  }
  std::string HowItEnded() {
    if (running()) return "is still running";
    if (WIFSIGNALED(status_)) return "killed by signal " + std::to_string(WTERMSIG(status_));
    return "exited with status " + std::to_string(WEXITSTATUS(status_));
  }

 private:
  [[noreturn]] static void RunChild() {
    try {
      LcmBus bus;
      bus.SubscribeRaw(kVictim, [&bus](const std::string&, const void* data, int size) {
        bus.PublishRaw(kEcho, data, size);
      });
      // Bounded, so a lost parent never leaves it behind.
      const double deadline = MonotonicSeconds() + 120.0;
      while (MonotonicSeconds() < deadline) bus.Handle(100);
    } catch (...) {
      std::_Exit(3);
    }
    std::_Exit(0);
  }

  pid_t pid_ = -1;
  int status_ = 0;
};

// The multicast group and port of the LCM URL ("udpm://239.255.76.67:7667?...").
sockaddr_in GroupOf(const std::string& url) {
  const std::string prefix = "udpm://";
  EXPECT_EQ(url.rfind(prefix, 0), 0u) << url;
  const size_t colon = url.find(':', prefix.size());
  const size_t end = url.find('?', colon);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(
      std::stoi(url.substr(colon + 1, end == std::string::npos ? end : end - colon - 1))));
  EXPECT_EQ(
      inet_pton(AF_INET, url.substr(prefix.size(), colon - prefix.size()).c_str(), &addr.sin_addr),
      1)
      << url;
  return addr;
}

void Put32(std::vector<uint8_t>* out, uint32_t v) {
  const uint32_t be = htonl(v);
  const auto* p = reinterpret_cast<const uint8_t*>(&be);
  out->insert(out->end(), p, p + 4);
}

void Put16(std::vector<uint8_t>* out, uint16_t v) {
  const uint16_t be = htons(v);
  const auto* p = reinterpret_cast<const uint8_t*>(&be);
  out->insert(out->end(), p, p + 2);
}

// An LC03 packet: magic, msg seqno, msg size, fragment offset, fragment number, fragments in
// the message (all big-endian); fragment 0 then carries the NUL-terminated channel name.
std::vector<uint8_t> Lc03(uint32_t seqno, uint32_t msg_size, uint32_t offset, uint16_t fragment_no,
                          uint16_t fragments, bool with_channel, size_t total_size) {
  std::vector<uint8_t> p;
  Put32(&p, 0x4c433033);
  Put32(&p, seqno);
  Put32(&p, msg_size);
  Put32(&p, offset);
  Put16(&p, fragment_no);
  Put16(&p, fragments);
  if (with_channel) p.insert(p.end(), kVictim, kVictim + std::strlen(kVictim) + 1);
  if (p.size() < total_size) p.resize(total_size, 0xAB);
  p.resize(total_size);
  return p;
}

class LcmFragmentNetnsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    BDRL_SKIP_WITHOUT_NETNS();
    subscriber_ = std::make_unique<EchoSubscriber>();
    bus_ = std::make_unique<LcmBus>();
    bus_->SubscribeRaw(kEcho, [this](const std::string&, const void* data, int size) {
      const auto* bytes = static_cast<const uint8_t*>(data);
      echoed_.assign(bytes, bytes + size);
    });
  }

  // Publishes `payload` on kVictim (again every 200 ms, the subscriber may still be starting)
  // until it comes back on kEcho, the subscriber dies, or `timeout_s` passes.
  bool Echoed(const std::vector<uint8_t>& payload, double timeout_s) {
    echoed_.clear();
    const double deadline = MonotonicSeconds() + timeout_s;
    while (MonotonicSeconds() < deadline && subscriber_->running()) {
      bus_->PublishRaw(kVictim, payload.data(), static_cast<int>(payload.size()));
      if (testing::HandleUntil(
              *bus_, [&] { return echoed_ == payload; }, 0.2))
        return true;
    }
    return false;
  }

  void SendRaw(const std::vector<uint8_t>& packet) {
    const int fd = socket(AF_INET, SOCK_DGRAM, 0);
    ASSERT_GE(fd, 0) << std::strerror(errno);
    const sockaddr_in group = GroupOf(bus_->url());
    const ssize_t sent = sendto(fd, packet.data(), packet.size(), 0,
                                reinterpret_cast<const sockaddr*>(&group), sizeof(group));
    const int err = errno;
    close(fd);
    ASSERT_EQ(sent, static_cast<ssize_t>(packet.size())) << std::strerror(err);
  }

  std::unique_ptr<EchoSubscriber> subscriber_;
  std::unique_ptr<LcmBus> bus_;
  std::vector<uint8_t> echoed_;
};

TEST_F(LcmFragmentNetnsTest, CraftedFragmentsDoNotCrashSubscriber) {
  const std::vector<uint8_t> hello = {'h', 'e', 'l', 'l', 'o'};
  ASSERT_TRUE(Echoed(hello, 20.0)) << "subscriber never echoed; it " << subscriber_->HowItEnded();

  // The reported packet: 552 bytes, fragment 0 of 2 of a 1024-byte message at offset
  // 0xFFFFFF00; offset + 515 payload bytes wraps to 259 <= 1024.
  SendRaw(Lc03(7, 1024, 0xFFFFFF00u, 0, 2, true, 552));
  // Other wrap-prone inputs of the same path: shorter than the 20-byte header, no fragments
  // (fragments_remaining would wrap), a fragment number past the count, and a channel name that
  // runs past the end of the packet.
  SendRaw(Lc03(8, 1024, 0, 0, 2, false, 12));
  SendRaw(Lc03(9, 1024, 0, 0, 0, true, 552));
  SendRaw(Lc03(10, 1024, 0, 5, 2, true, 552));
  SendRaw(Lc03(11, 1024, 0, 0, 2, true, 28));

  const std::vector<uint8_t> after = {'a', 'f', 't', 'e', 'r'};
  EXPECT_TRUE(Echoed(after, 20.0))
      << "subscriber did not survive the crafted packets: it " << subscriber_->HowItEnded();
  // A real fragmented message (several LC03 packets each way) still goes through.
  std::vector<uint8_t> big(200 * 1024);
  for (size_t i = 0; i < big.size(); ++i) big[i] = static_cast<uint8_t>(i * 131 + 7);
  EXPECT_TRUE(Echoed(big, 20.0)) << "no echo of a fragmented message: subscriber "
                                 << subscriber_->HowItEnded();
  EXPECT_TRUE(subscriber_->running());
}

}  // namespace
}  // namespace bdrl
