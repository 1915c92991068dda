// RecordOutbox: records stay until an acknowledgement of the agent's timeline covers them; an
// acknowledgement that shows a gap is answered with the missing records (not more often than
// resend_after_s, at most max_burst at once); a full outbox drops its oldest, counted.
#include "agent_service/record_outbox.h"

#include <gtest/gtest.h>

#include <vector>

namespace bdrl::agent {
namespace {

constexpr int64_t kTimeline = 1700000000000000;

std::vector<int64_t> Numbers(const std::vector<RecordOutbox::Message>& messages) {
  std::vector<int64_t> out;
  for (const auto& m : messages) out.push_back(m.record);
  return out;
}

void AddRecords(RecordOutbox& box, int64_t first, int64_t last, double now_s) {
  for (int64_t r = first; r <= last; ++r) {
    box.Add(r, r % 2 ? "AGENT_EVAL" : "AGENT_EPISODE", {static_cast<uint8_t>(r)}, now_s);
  }
}

TEST(RecordOutboxTest, AcknowledgedRecordsLeave) {
  RecordOutbox box(kTimeline);
  EXPECT_FALSE(box.heard());
  AddRecords(box, 0, 4, 0.0);
  EXPECT_EQ(box.pending(), 5u);
  EXPECT_TRUE(box.OnAck(kTimeline, 3, 0.1).empty());  // 3 and 4 are too fresh to re-send
  EXPECT_TRUE(box.heard());
  EXPECT_EQ(box.pending(), 2u);
  EXPECT_EQ(box.acknowledged(), 3);
  EXPECT_EQ(box.DescribePending(), "3-4");
  EXPECT_TRUE(box.OnAck(kTimeline, 5, 0.2).empty());
  EXPECT_EQ(box.pending(), 0u);
  EXPECT_EQ(box.published(), 5);
  EXPECT_EQ(box.resent(), 0);
}

TEST(RecordOutboxTest, AGapIsAnsweredWithTheMissingRecords) {
  RecordOutboxOptions options;
  options.resend_after_s = 1.0;
  RecordOutbox box(kTimeline, options);
  AddRecords(box, 0, 9, 0.0);
  // A logger back after a pause: it holds 0-3.
  const auto resend = box.OnAck(kTimeline, 4, 5.0);
  EXPECT_EQ(Numbers(resend), (std::vector<int64_t>{4, 5, 6, 7, 8, 9}));
  EXPECT_EQ(resend[1].channel, "AGENT_EVAL");
  EXPECT_EQ(resend[1].bytes, std::vector<uint8_t>{5});  // as first sent
  EXPECT_EQ(box.resent(), 6);
  // The acknowledgement of the first re-sent one comes before the rest arrive: no second copy.
  EXPECT_TRUE(box.OnAck(kTimeline, 5, 5.1).empty());
  EXPECT_EQ(Numbers(box.OnAck(kTimeline, 5, 6.2)), (std::vector<int64_t>{5, 6, 7, 8, 9}));
}

TEST(RecordOutboxTest, AnotherTimelinesAcknowledgementRemovesNothing) {
  RecordOutbox box(kTimeline);
  AddRecords(box, 10, 12, 0.0);
  // A restarted logger that has not seen this timeline yet, or one that acknowledges another.
  EXPECT_EQ(Numbers(box.OnAck(0, 0, 2.0)), (std::vector<int64_t>{10, 11, 12}));
  EXPECT_EQ(Numbers(box.OnAck(kTimeline - 1, 99, 4.0)), (std::vector<int64_t>{10, 11, 12}));
  EXPECT_EQ(box.pending(), 3u);
  EXPECT_EQ(box.acknowledged(), 0);
}

TEST(RecordOutboxTest, BurstsAreBounded) {
  RecordOutboxOptions options;
  options.max_burst = 4;
  RecordOutbox box(kTimeline, options);
  AddRecords(box, 0, 9, 0.0);
  EXPECT_EQ(Numbers(box.OnAck(kTimeline, 0, 2.0)), (std::vector<int64_t>{0, 1, 2, 3}));
  EXPECT_EQ(Numbers(box.OnAck(kTimeline, 0, 2.1)), (std::vector<int64_t>{4, 5, 6, 7}));
  EXPECT_EQ(Numbers(box.OnAck(kTimeline, 0, 2.2)), (std::vector<int64_t>{8, 9}));
}

TEST(RecordOutboxTest, AFullOutboxDropsTheOldestAndCountsIt) {
  RecordOutboxOptions options;
  options.capacity = 3;
  RecordOutbox box(kTimeline, options);
  AddRecords(box, 0, 4, 0.0);
  EXPECT_EQ(box.pending(), 3u);
  EXPECT_EQ(box.dropped(), 2);
  EXPECT_EQ(box.DescribePending(), "2-4");
  EXPECT_EQ(box.published(), 5);
}

}  // namespace
}  // namespace bdrl::agent
