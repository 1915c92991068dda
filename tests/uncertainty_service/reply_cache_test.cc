#include "uncertainty_service/reply_cache.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

namespace bdrl::uncertainty {
namespace {

void Fill(ReplyCache& cache, int64_t seq, const std::string& run_id) {
  uncertainty_reply_t* slot = cache.Claim();
  slot->seq = seq;
  slot->run_id = run_id;
  slot->error = "reply " + std::to_string(seq);
}

TEST(ReplyCache, RejectsNoCapacity) {
  EXPECT_THROW(ReplyCache(0), std::invalid_argument);
  EXPECT_THROW(ReplyCache(-3), std::invalid_argument);
}

TEST(ReplyCache, EmptyFindsNothing) {
  // Unclaimed slots are default replies (seq 0, run ""): they must not match such a request.
  const ReplyCache cache(4);
  EXPECT_EQ(cache.Find(0, ""), nullptr);
}

TEST(ReplyCache, FindsByRunAndSeq) {
  ReplyCache cache(4);
  Fill(cache, 7, "a");
  Fill(cache, 8, "a");
  const uncertainty_reply_t* r = cache.Find(7, "a");
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->error, "reply 7");
  EXPECT_EQ(cache.Find(7, "b"), nullptr);  // another run's seq 7
  EXPECT_EQ(cache.Find(9, "a"), nullptr);
}

TEST(ReplyCache, EvictsTheOldest) {
  ReplyCache cache(3);
  for (int64_t seq = 1; seq <= 4; ++seq) Fill(cache, seq, "r");
  EXPECT_EQ(cache.Find(1, "r"), nullptr);  // overwritten by seq 4
  for (int64_t seq = 2; seq <= 4; ++seq) {
    ASSERT_NE(cache.Find(seq, "r"), nullptr) << seq;
    EXPECT_EQ(cache.Find(seq, "r")->error, "reply " + std::to_string(seq));
  }
  Fill(cache, 5, "r");
  EXPECT_EQ(cache.Find(2, "r"), nullptr);
  EXPECT_NE(cache.Find(3, "r"), nullptr);
}

TEST(ReplyCache, SlotsAreReusedInRingOrder) {
  ReplyCache cache(2);
  uncertainty_reply_t* a = cache.Claim();
  uncertainty_reply_t* b = cache.Claim();
  EXPECT_NE(a, b);
  EXPECT_EQ(cache.Claim(), a);
  EXPECT_EQ(cache.Claim(), b);
  EXPECT_EQ(cache.capacity(), 2);
}

}  // namespace
}  // namespace bdrl::uncertainty
