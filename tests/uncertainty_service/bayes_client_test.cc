// BayesClient, the agent's side of bdrl-uncertainty, over the in-process memq:// bus with a
// scripted service in the same process (a handler on BAYES_REQUEST that answers, stays silent
// or answers wrongly): a lost request is sent again under the same seq; late replies of an
// earlier step and foreign runs' replies are ignored; no reply or an error reply runs the
// policy's actions as a degraded step; a service that answers again ends the degraded mode.
#include "uncertainty_service/uncertainty_client.h"

#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

#include "bdrl/uncertainty_reply_t.hpp"
#include "bdrl/uncertainty_request_t.hpp"
#include "common/lcm_bus.h"
#include "uncertainty_service/uncertainty_protocol.h"

namespace bdrl::uncertainty {
namespace {

constexpr int kEnvs = 2, kInput = 5, kAct = 4;

// The reply a service would send to `request`: every action `value`, source Bayes.
uncertainty_reply_t ReplyTo(const uncertainty_request_t& request, float value,
                            int8_t status = uncertainty_reply_t::STATUS_OK) {
  uncertainty_reply_t r{};
  r.run_id = request.run_id;
  r.seq = request.seq;
  r.status = status;
  r.num_envs = request.num_envs;
  r.action_dim = request.action_dim;
  const auto n = static_cast<size_t>(r.num_envs), k = static_cast<size_t>(r.action_dim);
  r.action.assign(n, std::vector<float>(k, value));
  r.source.assign(n, uncertainty_reply_t::SOURCE_BAYES);
  r.u_model.assign(n, 0.25f);
  r.u_aleatoric.assign(n, 0.5f);
  r.u_reward.assign(n, 0.75f);
  r.acceptance_rate.assign(n, 0.5f);
  r.mean_action.assign(n, std::vector<float>(k, value));
  r.mean_advantage.assign(n, 1.5f);
  return r;
}

class BayesClientTest : public ::testing::Test {
 protected:
  BayesClientTest() : bus_("memq://") {
    bus_.Subscribe<uncertainty_request_t>(
        kBayesRequestChannel, [this](const std::string&, const uncertainty_request_t& r) {
          requests_.push_back(r);
          if (service_) service_(r);
        });
  }

  // One step of kEnvs envs; policy actions 0.1.
  bool Step(BayesClient& client, rl::Selection* out) {
    const std::vector<float> inputs(kEnvs * kInput, 0.0f), prev(kEnvs * kAct, 0.0f);
    return client.Select(inputs.data(), prev.data(), policy_.data(), kEnvs, kInput, kAct, false, 3,
                         out);
  }

  // How many requests carried `seq`.
  int Count(int64_t seq) const {
    int c = 0;
    for (const auto& r : requests_) c += r.seq == seq ? 1 : 0;
    return c;
  }

  LcmBus bus_;
  std::vector<uncertainty_request_t> requests_;
  std::function<void(const uncertainty_request_t&)> service_;
  const std::vector<float> policy_ = std::vector<float>(kEnvs * kAct, 0.1f);
};

TEST_F(BayesClientTest, ALostRequestIsSentAgainUnderTheSameSeq) {
  BayesClient client(bus_, "run", 10000, 5, 20);  // a long timeout: only a reply ends the step
  service_ = [this](const uncertainty_request_t& r) {
    if (Count(r.seq) >= 2) bus_.Publish(kBayesReplyChannel, ReplyTo(r, 0.5f));  // first lost
  };
  rl::Selection out;
  ASSERT_TRUE(Step(client, &out));
  ASSERT_GE(requests_.size(), 2u);
  for (const auto& r : requests_) EXPECT_EQ(r.seq, requests_[0].seq);
  EXPECT_EQ(requests_[0].num_envs, kEnvs);
  EXPECT_EQ(requests_[0].state_dim, kInput);
  EXPECT_EQ(out.action, std::vector<float>(kEnvs * kAct, 0.5f));
  EXPECT_EQ(out.source, std::vector<int8_t>(kEnvs, rl::kSourceBayes));
  EXPECT_EQ(out.u_model, std::vector<float>(kEnvs, 0.25f));
  EXPECT_EQ(out.u_reward, std::vector<float>(kEnvs, 0.75f));
  EXPECT_EQ(out.mean_advantage, std::vector<float>(kEnvs, 1.5f));
  EXPECT_EQ(client.degraded_steps(), 0);
  EXPECT_FALSE(client.degraded());
  // The next step is a new request with the next seq.
  ASSERT_TRUE(Step(client, &out));
  EXPECT_EQ(requests_.back().seq, requests_[0].seq + 1);
}

TEST_F(BayesClientTest, LateAndForeignRepliesAreIgnored) {
  BayesClient client(bus_, "run", 10000, 5, 20);
  uncertainty_request_t previous{};
  service_ = [&](const uncertainty_request_t& r) {
    if (previous.seq == 0) {  // the first step: answered at once
      previous = r;
      bus_.Publish(kBayesReplyChannel, ReplyTo(r, 0.5f));
      return;
    }
    if (Count(r.seq) == 1) {
      // The first request of step 2 gets the stale answer of step 1 and another run's answer
      // under this seq; only the retransmission gets its own.
      bus_.Publish(kBayesReplyChannel, ReplyTo(previous, -0.9f));
      uncertainty_reply_t foreign = ReplyTo(r, 0.9f);
      foreign.run_id = "other";
      bus_.Publish(kBayesReplyChannel, foreign);
      return;
    }
    bus_.Publish(kBayesReplyChannel, ReplyTo(r, -0.25f));
  };
  rl::Selection out;
  ASSERT_TRUE(Step(client, &out));
  EXPECT_EQ(out.action, std::vector<float>(kEnvs * kAct, 0.5f));
  ASSERT_TRUE(Step(client, &out));
  EXPECT_EQ(out.action, std::vector<float>(kEnvs * kAct, -0.25f));
  EXPECT_GE(Count(requests_.back().seq), 2);
  EXPECT_EQ(client.degraded_steps(), 0);
}

TEST_F(BayesClientTest, NoReplyOrAnErrorReplyRunsThePolicyAndCountsADegradedStep) {
  BayesClient client(bus_, "run", 30, 5, 10);
  rl::Selection out;
  // No service at all: the policy's actions, sources and zero uncertainties.
  EXPECT_FALSE(Step(client, &out));
  EXPECT_EQ(out.action, policy_);
  EXPECT_EQ(out.mean_action, policy_);
  EXPECT_EQ(out.source, std::vector<int8_t>(kEnvs, rl::kSourcePolicy));
  EXPECT_EQ(out.u_model, std::vector<float>(kEnvs, 0.0f));
  EXPECT_EQ(client.degraded_steps(), 1);
  EXPECT_TRUE(client.degraded());
  EXPECT_EQ(client.error_replies(), 0);
  EXPECT_GE(requests_.size(), 1u);
  for (const auto& r : requests_) EXPECT_EQ(r.seq, requests_[0].seq);

  // An error reply (bad request) or one of the wrong size is not used either.
  service_ = [this](const uncertainty_request_t& r) {
    bus_.Publish(kBayesReplyChannel, ReplyTo(r, 0.5f, uncertainty_reply_t::STATUS_BAD_REQUEST));
  };
  EXPECT_FALSE(Step(client, &out));
  EXPECT_EQ(out.action, policy_);
  EXPECT_EQ(client.error_replies(), 1);
  service_ = [this](const uncertainty_request_t& r) {
    uncertainty_request_t fewer = r;
    fewer.num_envs = 1;
    bus_.Publish(kBayesReplyChannel, ReplyTo(fewer, 0.5f));
  };
  EXPECT_FALSE(Step(client, &out));
  EXPECT_EQ(out.action, policy_);
  EXPECT_EQ(client.error_replies(), 2);
  EXPECT_EQ(client.degraded_steps(), 3);

  // The service is back: the next step uses its reply and the degraded mode ends.
  service_ = [this](const uncertainty_request_t& r) {
    bus_.Publish(kBayesReplyChannel, ReplyTo(r, 0.5f, uncertainty_reply_t::STATUS_WARMING_UP));
  };
  EXPECT_TRUE(Step(client, &out));
  EXPECT_EQ(out.action, std::vector<float>(kEnvs * kAct, 0.5f));
  EXPECT_FALSE(client.degraded());
  EXPECT_EQ(client.degraded_steps(), 3);
}

}  // namespace
}  // namespace bdrl::uncertainty
