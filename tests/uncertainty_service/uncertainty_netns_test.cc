// bdrl-uncertainty as a real process over UDP multicast, inside a private network namespace
// (tests/netns_run.sh): replies carry the request's run_id and seq, a bad request gets an error
// reply, a retransmitted seq gets the cached reply, garbage and episodes show on the heartbeat.
#include <gtest/gtest.h>

#include <map>
#include <memory>

#include "bdrl/heartbeat_t.hpp"
#include "bdrl/training_stats_t.hpp"
#include "bdrl/uncertainty_reply_t.hpp"
#include "common/clock.h"
#include "common/heartbeat.h"
#include "common/lcm_bus.h"
#include "support/child_process.h"
#include "support/handle_until.h"
#include "uncertainty_service/synthetic_episodes.h"

namespace bdrl::uncertainty {
namespace {

const std::string kService = BDRL_BINARY_DIR "/uncertainty_service/bdrl-uncertainty";

class UncertaintyNetnsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    BDRL_SKIP_WITHOUT_NETNS();
    bus_ = std::make_unique<LcmBus>();
    bus_->Subscribe<heartbeat_t>(kHeartbeatChannel,
                                 [this](const std::string&, const heartbeat_t& b) {
                                   if (b.service == "bdrl-uncertainty") beat_ = b;
                                 });
    bus_->Subscribe<uncertainty_reply_t>(
        "BAYES_UNCERTAINTY",
        [this](const std::string&, const uncertainty_reply_t& r) { replies_.push_back(r); });
    bus_->Subscribe<training_stats_t>(
        "BAYES_TRAIN", [this](const std::string&, const training_stats_t& s) { stats_ = s; });
    service_ = std::make_unique<bdrl::testing::ChildProcess>(std::vector<std::string>{
        kService, "--task", "FetchReach", "--run-id", "netns", "--mc-samples", "8", "--hidden",
        "32", "32", "--warmup-episodes", "1", "--warmup-updates", "3", "--stats-every", "1"});
    ASSERT_TRUE(WaitFor([this] { return beat_.seq > 0 || !beat_.service.empty(); }, 20.0))
        << "no heartbeat from bdrl-uncertainty";
  }

  template <typename Predicate>
  bool WaitFor(Predicate done, double timeout_s) {
    return testing::HandleUntil(*bus_, done, timeout_s);
  }

  // Sends the request until a reply with its seq arrives (UDP may drop either).
  uncertainty_reply_t Exchange(const uncertainty_request_t& request) {
    for (int attempt = 0; attempt < 20; ++attempt) {
      bus_->Publish("BAYES_REQUEST", request);
      const double deadline = MonotonicSeconds() + 0.25;
      while (MonotonicSeconds() < deadline) {
        bus_->Handle(10);
        for (const auto& r : replies_) {
          if (r.seq == request.seq && r.run_id == request.run_id) return r;
        }
      }
    }
    ADD_FAILURE() << "no reply to seq " << request.seq;
    return {};
  }

  int64_t Counter(const std::string& name) const {
    for (size_t i = 0; i < beat_.counter_names.size(); ++i) {
      if (beat_.counter_names[i] == name) return beat_.counter_values[i];
    }
    return -1;
  }

  std::unique_ptr<LcmBus> bus_;
  heartbeat_t beat_{};
  training_stats_t stats_{};
  std::vector<uncertainty_reply_t> replies_;
  std::unique_ptr<bdrl::testing::ChildProcess> service_;
};

TEST_F(UncertaintyNetnsTest, RepliesBadRequestsDuplicatesAndCounters) {
  const uncertainty_reply_t first = Exchange(synthetic::MakeRequest("netns", 1, 2, 13));
  EXPECT_EQ(first.status, uncertainty_reply_t::STATUS_WARMING_UP);
  ASSERT_EQ(first.num_envs, 2);
  EXPECT_GT(first.u_model[0], 0.0f);

  const uncertainty_reply_t bad = Exchange(synthetic::MakeRequest("netns", 2, 2, 28));
  EXPECT_EQ(bad.status, uncertainty_reply_t::STATUS_BAD_REQUEST);
  EXPECT_NE(bad.error.find("state_dim 28"), std::string::npos) << bad.error;

  replies_.clear();
  const uncertainty_reply_t again = Exchange(synthetic::MakeRequest("netns", 1, 2, 13));
  EXPECT_EQ(again.utime, first.utime);  // the cached reply
  EXPECT_EQ(again.action, first.action);

  // Another run's request is not answered; garbage is counted.
  bus_->Publish("BAYES_REQUEST", synthetic::MakeRequest("other", 9, 1, 13));
  const std::vector<uint8_t> garbage(64, 0xAB);
  bus_->PublishRaw("BAYES_REQUEST", garbage.data(), static_cast<int>(garbage.size()));

  std::mt19937_64 rng(4);
  const rl::Episode e = synthetic::RandomEpisode(50, 10, 4, rng);
  bus_->Publish("AGENT_EPISODE_DATA", synthetic::ToMessage(e, 10, 4, "netns", 0));
  EXPECT_TRUE(WaitFor([&] { return Counter("episodes_seen") == 1 && Counter("updates") >= 3; }, 10))
      << "episodes_seen " << Counter("episodes_seen") << ", updates " << Counter("updates");
  EXPECT_TRUE(WaitFor([&] { return Counter("decode_error") >= 1; }, 5.0));
  EXPECT_EQ(Counter("bad_request"), 1);
  EXPECT_GE(Counter("duplicates"), 1);
  EXPECT_EQ(Counter("foreign"), 1);
  EXPECT_GE(Counter("requests"), 3);

  const uncertainty_reply_t warm = Exchange(synthetic::MakeRequest("netns", 3, 2, 13));
  EXPECT_EQ(warm.status, uncertainty_reply_t::STATUS_OK);
  EXPECT_TRUE(WaitFor([&] { return stats_.source == "uncertainty"; }, 5.0));
  EXPECT_EQ(stats_.algorithm, "bayes");
  EXPECT_EQ(stats_.run_id, "netns");
  EXPECT_TRUE(service_->running());
}

}  // namespace
}  // namespace bdrl::uncertainty
