// WorkQueue: FIFO order, drops when full or closed, timeouts, drain after Close(), discard, and
// a blocked consumer woken by a push from another thread and by Close().
#include "common/work_queue.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace bdrl {
namespace {

using std::chrono::milliseconds;

TEST(WorkQueueTest, PopsInPushOrder) {
  WorkQueue<int> queue;
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(queue.Push(int{i}));
  EXPECT_EQ(queue.size(), 5u);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(queue.Pop(), std::optional<int>(i));
  EXPECT_EQ(queue.size(), 0u);
  EXPECT_EQ(queue.dropped(), 0);
}

TEST(WorkQueueTest, FullQueueRefusesAndCountsWithoutTouchingTheItem) {
  WorkQueue<std::string> queue(2);
  EXPECT_EQ(queue.capacity(), 2u);
  std::string a = "a", b = "b", c = "c";
  EXPECT_TRUE(queue.Push(std::move(a)));
  EXPECT_TRUE(queue.Push(std::move(b)));
  EXPECT_FALSE(queue.Push(std::move(c)));
  EXPECT_EQ(c, "c");  // a refused item stays with the caller (for its log line)
  EXPECT_FALSE(queue.Push(std::string("d")));
  EXPECT_EQ(queue.dropped(), 2);
  EXPECT_EQ(queue.size(), 2u);
  // Room again after a pop.
  EXPECT_EQ(queue.Pop(), std::optional<std::string>("a"));
  EXPECT_TRUE(queue.Push(std::string("e")));
  EXPECT_EQ(queue.Pop(), std::optional<std::string>("b"));
  EXPECT_EQ(queue.Pop(), std::optional<std::string>("e"));
  EXPECT_EQ(queue.dropped(), 2);
}

TEST(WorkQueueTest, PushOfAnLvalueQueuesACopy) {
  WorkQueue<std::string> queue(1);
  const std::string item = "x";
  EXPECT_TRUE(queue.Push(item));
  EXPECT_FALSE(queue.Push(item));
  EXPECT_EQ(item, "x");
  EXPECT_EQ(queue.Pop(), std::optional<std::string>("x"));
  EXPECT_EQ(queue.dropped(), 1);
}

TEST(WorkQueueTest, MoveOnlyItems) {
  WorkQueue<std::unique_ptr<int>> queue(1);
  EXPECT_TRUE(queue.Push(std::make_unique<int>(7)));
  auto refused = std::make_unique<int>(8);
  EXPECT_FALSE(queue.Push(std::move(refused)));
  ASSERT_NE(refused, nullptr);
  EXPECT_EQ(*refused, 8);
  std::optional<std::unique_ptr<int>> item = queue.Pop();
  ASSERT_TRUE(item.has_value());
  EXPECT_EQ(**item, 7);
}

TEST(WorkQueueTest, PopForTimesOutOnAnEmptyQueue) {
  WorkQueue<int> queue;
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(queue.PopFor(milliseconds(30)), std::nullopt);
  EXPECT_GE(std::chrono::steady_clock::now() - start, milliseconds(30));
  ASSERT_TRUE(queue.Push(3));
  EXPECT_EQ(queue.PopFor(milliseconds(0)), std::optional<int>(3));
}

TEST(WorkQueueTest, CloseDrainsWhatIsQueuedThenEnds) {
  WorkQueue<int> queue(4);
  ASSERT_TRUE(queue.Push(1));
  ASSERT_TRUE(queue.Push(2));
  queue.Close();
  EXPECT_TRUE(queue.closed());
  EXPECT_FALSE(queue.Push(3));
  EXPECT_EQ(queue.dropped(), 1);
  EXPECT_EQ(queue.Pop(), std::optional<int>(1));
  EXPECT_EQ(queue.PopFor(milliseconds(10)), std::optional<int>(2));
  EXPECT_EQ(queue.Pop(), std::nullopt);  // closed and empty: does not block
  EXPECT_EQ(queue.PopFor(std::chrono::hours(1)), std::nullopt);
}

TEST(WorkQueueTest, CloseAndDiscardDropsTheQueuedItems) {
  WorkQueue<int> queue(4);
  ASSERT_TRUE(queue.Push(1));
  ASSERT_TRUE(queue.Push(2));
  ASSERT_TRUE(queue.Push(3));
  EXPECT_EQ(queue.CloseAndDiscard(), 3u);
  EXPECT_EQ(queue.dropped(), 3);
  EXPECT_EQ(queue.size(), 0u);
  EXPECT_EQ(queue.Pop(), std::nullopt);
  EXPECT_FALSE(queue.Push(4));
  EXPECT_EQ(queue.dropped(), 4);
}

TEST(WorkQueueTest, PopAllForTakesEverythingInOrder) {
  WorkQueue<int> queue;
  std::deque<int> out{0};
  EXPECT_EQ(queue.PopAllFor(&out, milliseconds(5)), 0u);
  for (int i = 1; i <= 3; ++i) ASSERT_TRUE(queue.Push(int{i}));
  EXPECT_EQ(queue.PopAllFor(&out, milliseconds(5)), 3u);
  EXPECT_EQ(out, (std::deque<int>{0, 1, 2, 3}));  // appended after what was there
  EXPECT_EQ(queue.size(), 0u);
}

TEST(WorkQueueTest, BlockedPopWakesOnPushFromAnotherThread) {
  WorkQueue<int> queue;
  std::optional<int> got;
  std::thread consumer([&] { got = queue.Pop(); });
  ASSERT_TRUE(queue.Push(42));
  consumer.join();
  EXPECT_EQ(got, std::optional<int>(42));
}

TEST(WorkQueueTest, CloseWakesEveryBlockedConsumer) {
  WorkQueue<int> queue;
  std::atomic<int> ended{0};
  std::vector<std::thread> consumers;
  for (int i = 0; i < 3; ++i) {
    consumers.emplace_back([&] {
      while (queue.Pop()) {
      }
      ++ended;
    });
  }
  queue.Close();
  for (auto& t : consumers) t.join();
  EXPECT_EQ(ended.load(), 3);
}

TEST(WorkQueueTest, ConcurrentProducersAndConsumersLoseNothing) {
  constexpr int kProducers = 4, kItems = 2000;
  WorkQueue<int> queue(16);
  std::atomic<int64_t> sum{0}, popped{0};
  std::vector<std::thread> consumers;
  for (int c = 0; c < 2; ++c) {
    consumers.emplace_back([&] {
      while (std::optional<int> item = queue.Pop()) {
        sum += *item;
        ++popped;
      }
    });
  }
  std::atomic<int64_t> pushed_sum{0}, pushed{0};
  std::vector<std::thread> producers;
  for (int p = 0; p < kProducers; ++p) {
    producers.emplace_back([&, p] {
      for (int i = 1; i <= kItems; ++i) {
        const int value = p * kItems + i;
        if (queue.Push(int{value})) {
          pushed_sum += value;
          ++pushed;
        }
      }
    });
  }
  for (auto& t : producers) t.join();
  queue.Close();  // drain: the consumers take what is left, then end
  for (auto& t : consumers) t.join();
  EXPECT_EQ(popped.load(), pushed.load());
  EXPECT_EQ(sum.load(), pushed_sum.load());
  EXPECT_EQ(pushed.load() + queue.dropped(), int64_t{kProducers} * kItems);
}

}  // namespace
}  // namespace bdrl
