// LcmBus over the in-process memq:// provider: typed round trip, decode errors reach the
// error callback, handler exceptions are contained, unsubscribe stops delivery.
#include "common/lcm_bus.h"

#include <gtest/gtest.h>

#include <stdexcept>

#include "bdrl/heartbeat_t.hpp"
#include "bdrl/uncertainty_request_t.hpp"
#include "common/counters.h"
#include "common/heartbeat.h"
#include "lcmtypes/sample_messages.h"

namespace bdrl {
namespace {

TEST(LcmBusTest, TypedRoundTrip) {
  LcmBus bus("memq://");
  heartbeat_t received;
  int count = 0;
  bus.Subscribe<heartbeat_t>("HB", [&](const std::string& channel, const heartbeat_t& msg) {
    EXPECT_EQ(channel, "HB");
    received = msg;
    ++count;
  });
  heartbeat_t msg;
  msg.service = "svc";
  msg.num_counters = 1;
  msg.counter_names = {"x"};
  msg.counter_values = {42};
  bus.Publish("HB", msg);
  EXPECT_EQ(bus.Handle(100), 1);
  ASSERT_EQ(count, 1);
  EXPECT_EQ(received.service, "svc");
  EXPECT_EQ(received.counter_values.at(0), 42);
}

TEST(LcmBusTest, UndecodableMessageGoesToErrorCallback) {
  LcmBus bus("memq://");
  int good = 0;
  std::string reason;
  bus.Subscribe<heartbeat_t>(
      "HB", [&](const std::string&, const heartbeat_t&) { ++good; },
      [&](const std::string&, const std::string& why) { reason = why; });
  const char garbage[] = "definitely not a heartbeat";
  bus.PublishRaw("HB", garbage, sizeof(garbage));
  bus.Handle(100);
  EXPECT_EQ(good, 0);
  EXPECT_NE(reason.find("heartbeat_t"), std::string::npos);
}

// The raw bytes that killed bdrl-uncertainty (a run_id length of INT32_MIN; num_envs 2^28)
// are dropped before the decoder, reported, and the next valid request is handled.
TEST(LcmBusTest, HostileRequestsNeverReachTheDecoderOrTheHandler) {
  LcmBus bus("memq://");
  std::vector<int64_t> handled;
  std::vector<std::string> errors;
  bus.Subscribe<uncertainty_request_t>(
      "BAYES_REQUEST",
      [&](const std::string&, const uncertainty_request_t& msg) { handled.push_back(msg.seq); },
      [&](const std::string&, const std::string& why) { errors.push_back(why); });
  for (const auto& bytes :
       {samples::HostileRequestStringLength(), samples::HostileRequestNumEnvs()}) {
    bus.PublishRaw("BAYES_REQUEST", bytes.data(), static_cast<int>(bytes.size()));
  }
  bus.Handle(100);
  EXPECT_TRUE(handled.empty());
  ASSERT_EQ(errors.size(), 2u);
  EXPECT_NE(errors[0].find("uncertainty_request_t fails validation"), std::string::npos)
      << errors[0];
  EXPECT_NE(errors[0].find("run_id"), std::string::npos) << errors[0];
  EXPECT_NE(errors[1].find("num_envs"), std::string::npos) << errors[1];
  bus.Publish("BAYES_REQUEST", samples::Request("run", 2, 13, 4));
  bus.Handle(100);
  EXPECT_EQ(handled, (std::vector<int64_t>{42}));
}

TEST(LcmBusTest, RejectionsAreCountedWithoutAnErrorCallback) {
  LcmBus bus("memq://");
  int handled = 0;
  bus.Subscribe<heartbeat_t>("HB", [&](const std::string&, const heartbeat_t&) { ++handled; });
  auto bytes = testing::Encode(samples::Heartbeat());
  samples::PutInt32(bytes, 16, INT32_MIN);  // run_id length
  bus.PublishRaw("HB", bytes.data(), static_cast<int>(bytes.size()));
  bytes = testing::Encode(samples::Heartbeat());
  bytes.push_back(0);  // trailing byte
  bus.PublishRaw("HB", bytes.data(), static_cast<int>(bytes.size()));
  bus.Publish("HB", samples::Heartbeat());
  bus.Handle(100);
  EXPECT_EQ(handled, 1);
  EXPECT_EQ(bus.rejected(), 2);
}

TEST(LcmBusTest, HandlerExceptionIsCountedNotPropagated) {
  LcmBus bus("memq://");
  bus.SubscribeRaw("X",
                   [](const std::string&, const void*, int) { throw std::runtime_error("boom"); });
  const char byte = 1;
  bus.PublishRaw("X", &byte, 1);
  EXPECT_NO_THROW(bus.Handle(100));
  EXPECT_EQ(bus.handler_errors(), 1);
  EXPECT_NE(bus.last_handler_error().find("boom"), std::string::npos);
}

TEST(LcmBusTest, UnsubscribeStopsDelivery) {
  LcmBus bus("memq://");
  int count = 0;
  const int id = bus.SubscribeRaw("X", [&](const std::string&, const void*, int) { ++count; });
  const char byte = 1;
  bus.PublishRaw("X", &byte, 1);
  bus.Handle(100);
  bus.Unsubscribe(id);
  bus.PublishRaw("X", &byte, 1);
  bus.Handle(20);
  EXPECT_EQ(count, 1);
}

TEST(LcmBusTest, InvalidChannelThrows) {
  LcmBus bus("memq://");
  const char byte = 1;
  EXPECT_THROW(bus.PublishRaw("", &byte, 1), std::runtime_error);
  EXPECT_THROW(bus.PublishRaw(std::string(64, 'A'), &byte, 1), std::runtime_error);
}

TEST(LcmBusTest, BadUrlFailsWithClearMessage) {
  try {
    LcmBus bus("nosuchprovider://x");
    FAIL() << "expected an exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("nosuchprovider://x"), std::string::npos);
  }
}

TEST(LcmBusTest, ResolveUrlPrefersArgumentThenEnvironment) {
  EXPECT_EQ(ResolveLcmUrl("memq://"), "memq://");
  setenv("LCM_DEFAULT_URL", "udpm://239.255.76.67:7670?ttl=0", 1);
  EXPECT_EQ(ResolveLcmUrl(""), "udpm://239.255.76.67:7670?ttl=0");
  unsetenv("LCM_DEFAULT_URL");
  EXPECT_EQ(ResolveLcmUrl(""), kDefaultLcmUrl);
}

TEST(HeartbeatTest, BeatsOnPeriodAndOnStateChange) {
  Heartbeat beat("bdrl-test", "one", "run-1", 1.0);
  CounterSet counters;
  const int steps = counters.Register("steps");
  counters.Add(steps, 5);
  EXPECT_TRUE(beat.Due(0.0));  // the first beat is due at once
  heartbeat_t msg = beat.Build(0.0, counters, 12.5);
  EXPECT_EQ(msg.seq, 0);
  EXPECT_EQ(msg.state, heartbeat_t::STATE_STARTING);
  EXPECT_EQ(msg.run_id, "run-1");
  EXPECT_EQ(msg.rate_hz, 12.5);
  ASSERT_EQ(msg.num_counters, 1);
  EXPECT_EQ(msg.counter_names[0], "steps");
  EXPECT_EQ(msg.counter_values[0], 5);
  EXPECT_FALSE(beat.Due(0.5));
  EXPECT_TRUE(beat.Due(1.0));
  EXPECT_TRUE(beat.SetState(heartbeat_t::STATE_OK, "serving"));
  EXPECT_TRUE(beat.Due(0.6));  // a state change beats at once
  msg = beat.Build(0.6, counters, 0.0);
  EXPECT_EQ(msg.seq, 1);
  EXPECT_EQ(msg.message, "serving");
  EXPECT_FALSE(beat.SetState(heartbeat_t::STATE_OK, "serving"));
  EXPECT_FALSE(beat.Due(1.0));
}

TEST(CounterSetTest, RegisterIsIdempotentAndOrdered) {
  CounterSet counters;
  EXPECT_EQ(counters.Register("a"), 0);
  EXPECT_EQ(counters.Register("b"), 1);
  EXPECT_EQ(counters.Register("a"), 0);
  counters.Add("b", 3);
  counters.Add("c");
  EXPECT_EQ(counters.Get("b"), 3);
  EXPECT_EQ(counters.Get("c"), 1);
  EXPECT_EQ(counters.Get("missing"), 0);
  EXPECT_EQ(counters.names(), (std::vector<std::string>{"a", "b", "c"}));
}

}  // namespace
}  // namespace bdrl
