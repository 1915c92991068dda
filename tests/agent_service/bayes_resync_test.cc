// BayesResync without LCM: which episodes a restarted bdrl-uncertainty gets re-sent, at what
// rate, and what is kept meanwhile.
#include "agent_service/bayes_resync.h"

#include <gtest/gtest.h>

#include <vector>

namespace bdrl::agent {
namespace {

std::vector<uint8_t> Bytes(int64_t episode) {
  return std::vector<uint8_t>(100, static_cast<uint8_t>(episode));
}

std::vector<int64_t> Indices(const std::vector<BayesResync::Episode>& episodes) {
  std::vector<int64_t> out;
  for (const auto& e : episodes) out.push_back(e.episode);
  return out;
}

TEST(BayesResyncTest, ARestartBeforeAnyCheckpointGetsEveryEpisodeBack) {
  BayesResync r;
  EXPECT_FALSE(r.OnServiceBeat(100, 0, 0, 0.0));  // the first incarnation seen
  for (int64_t e = 0; e < 12; ++e) r.Keep(e, Bytes(e), 1.0 + static_cast<double>(e));
  EXPECT_FALSE(r.OnServiceBeat(100, 12, 0, 0.0));
  EXPECT_TRUE(r.TakeResend(0.0).empty());        // nothing lost, nothing sent
  EXPECT_TRUE(r.OnServiceBeat(200, 0, 0, 0.0));  // killed before its first checkpoint
  EXPECT_EQ(r.restarts(), 1);
  EXPECT_EQ(r.previous_pid(), 100);
  EXPECT_EQ(r.queued_first(), 0);
  EXPECT_EQ(r.queued_count(), 12);
  std::vector<int64_t> sent;
  for (double t = 0.0; r.queued() > 0 && t < 10.0; t += 0.05) {
    for (const auto& e : r.TakeResend(t)) {
      EXPECT_EQ(e.bytes, Bytes(e.episode));  // unchanged
      sent.push_back(e.episode);
    }
  }
  std::vector<int64_t> all(12);
  for (int64_t e = 0; e < 12; ++e) all[static_cast<size_t>(e)] = e;
  EXPECT_EQ(sent, all);
  EXPECT_EQ(r.resent(), 12);
  EXPECT_FALSE(r.OnServiceBeat(200, 12, 0, 0.0));  // the same incarnation again: nothing new
  EXPECT_TRUE(r.TakeResend(20.0).empty());
}

TEST(BayesResyncTest, AFirstPidYoungerThanTheFirstSentEpisodeIsARestartNeverHeard) {
  // The service started at t = 0.5, was killed at about t = 4 before it beat a second time to
  // this agent, and its successor started at t = 5: its first beat heard is the successor's.
  BayesResync r;
  for (int64_t e = 0; e < 8; ++e) r.Keep(e, Bytes(e), 1.0 + 0.5 * static_cast<double>(e));
  ASSERT_TRUE(r.OnServiceBeat(200, 0, 0, 5.0));
  EXPECT_EQ(r.restarts(), 1);
  EXPECT_EQ(r.previous_pid(), 0);  // never heard
  EXPECT_EQ(r.queued_count(), 8);
  EXPECT_EQ(Indices(r.TakeResend(6.0)).size(), 8u);
  // The first pid heard from a process older than the first episode is no restart.
  BayesResync fresh;
  for (int64_t e = 0; e < 8; ++e) fresh.Keep(e, Bytes(e), 1.0 + static_cast<double>(e));
  EXPECT_FALSE(fresh.OnServiceBeat(100, 3, 0, 0.5));
  EXPECT_EQ(fresh.restarts(), 0);
  EXPECT_EQ(fresh.queued(), 0u);
  // Nor is any first pid before an episode was sent.
  BayesResync idle;
  EXPECT_FALSE(idle.OnServiceBeat(100, 0, 0, 7.0));
}

TEST(BayesResyncTest, OnlyWhatTheLoadedCheckpointLacksIsReSentAtABoundedRate) {
  BayesResyncOptions options;
  options.resend_per_s = 10.0;
  options.max_burst = 2;
  BayesResync r(options);
  r.OnServiceBeat(100, 0, 0, 0.0);
  for (int64_t e = 0; e < 10; ++e) r.Keep(e, Bytes(e), 1.0 + static_cast<double>(e));
  r.OnServiceBeat(100, 10, 4, 0.0);  // its checkpoint holds 0-3: no longer kept
  EXPECT_EQ(r.kept(), 6u);
  ASSERT_TRUE(r.OnServiceBeat(200, 4, 4, 0.0));  // loaded that checkpoint
  EXPECT_EQ(r.queued_first(), 4);
  EXPECT_EQ(r.queued_count(), 6);
  EXPECT_EQ(Indices(r.TakeResend(1.0)), (std::vector<int64_t>{4, 5}));  // a first burst
  EXPECT_TRUE(r.TakeResend(1.0).empty());
  EXPECT_EQ(Indices(r.TakeResend(1.1)), (std::vector<int64_t>{6}));     // 10 per second
  EXPECT_EQ(Indices(r.TakeResend(5.0)), (std::vector<int64_t>{7, 8}));  // never above a burst
  // A checkpoint beat while re-sending keeps what is still to go.
  r.OnServiceBeat(200, 10, 10, 0.0);
  EXPECT_EQ(Indices(r.TakeResend(6.0)), (std::vector<int64_t>{9}));
  EXPECT_EQ(r.queued(), 0u);
  r.OnServiceBeat(200, 10, 10, 0.0);
  EXPECT_EQ(r.kept(), 0u);
}

TEST(BayesResyncTest, ARestartDuringAReSendStartsOverFromTheNewCount) {
  BayesResync r;
  r.OnServiceBeat(100, 0, 0, 0.0);
  for (int64_t e = 0; e < 30; ++e) r.Keep(e, Bytes(e), 1.0 + static_cast<double>(e));
  ASSERT_TRUE(r.OnServiceBeat(200, 0, 0, 0.0));
  EXPECT_EQ(r.TakeResend(0.0).size(), 20u);      // the default burst
  ASSERT_TRUE(r.OnServiceBeat(300, 0, 0, 0.0));  // died again, before a checkpoint
  EXPECT_EQ(r.restarts(), 2);
  EXPECT_EQ(r.queued_count(), 30);
  EXPECT_EQ(r.TakeResend(1.0).front().episode, 0);
}

TEST(BayesResyncTest, TheByteBudgetDropsTheOldestAndCountsThem) {
  BayesResyncOptions options;
  options.max_bytes = 350;  // three episodes of 100 bytes
  BayesResync r(options);
  r.OnServiceBeat(100, 0, 0, 0.0);
  for (int64_t e = 0; e < 5; ++e) r.Keep(e, Bytes(e), 1.0 + static_cast<double>(e));
  EXPECT_EQ(r.kept(), 3u);
  EXPECT_EQ(r.dropped(), 2);
  ASSERT_TRUE(r.OnServiceBeat(200, 0, 0, 0.0));
  EXPECT_EQ(r.queued_first(), 2);  // 0 and 1 are gone
  EXPECT_EQ(Indices(r.TakeResend(0.0)), (std::vector<int64_t>{2, 3, 4}));
}

// After a resume from episode 100 the service may still report the checkpoint of the timeline the
// agent abandoned (111) until it rolls back: a count beyond the episodes kept drops nothing.
TEST(BayesResyncTest, ACheckpointCountBeyondTheKeptEpisodesIsStale) {
  BayesResync r;
  for (int64_t e = 100; e < 104; ++e) r.Keep(e, Bytes(e), static_cast<double>(e));
  EXPECT_FALSE(r.OnServiceBeat(100, 111, 111, 0.0));
  EXPECT_EQ(r.kept(), 4u);  // 100-103 are in no checkpoint of this timeline
  EXPECT_FALSE(r.OnServiceBeat(100, 104, 102, 0.0));  // rolled back, then checkpointed at 102
  EXPECT_EQ(r.kept(), 2u);
}

}  // namespace
}  // namespace bdrl::agent
