// WorkQueue<T>: a FIFO of work items handed from producer threads to consumer threads.
//
// Bounded or not: a push into a full queue is refused and counted in dropped(), so a producer
// (an LCM receive thread) is never blocked by a slow consumer. Pop blocks, forever or up to a
// timeout. Close() refuses further pushes (counted as dropped) and wakes every waiter; what is
// queued is still popped (drain) until the queue is empty, then Pop returns nothing.
// CloseAndDiscard() is Close() that also drops the queued items (counted), for a consumer that
// must stop now.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <limits>
#include <mutex>
#include <optional>
#include <utility>

namespace bdrl {

template <typename T>
class WorkQueue {
 public:
  static constexpr size_t kUnbounded = std::numeric_limits<size_t>::max();

  explicit WorkQueue(size_t capacity = kUnbounded) : capacity_(capacity) {}
  WorkQueue(const WorkQueue&) = delete;
  WorkQueue& operator=(const WorkQueue&) = delete;

  // Queues `item` and wakes one waiter; false, with `item` left as it was and the drop
  // counted, when the queue is full or closed.
  bool Push(T&& item) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (closed_ || items_.size() >= capacity_) {
        ++dropped_;
        return false;
      }
      items_.push_back(std::move(item));
    }
    ready_.notify_one();
    return true;
  }
  // Push of a copy of `item`.
  bool Push(const T& item) {
    T copy(item);
    return Push(std::move(copy));
  }

  // The oldest item; waits until there is one. Nothing once closed and empty.
  std::optional<T> Pop() {
    std::unique_lock<std::mutex> lock(mutex_);
    ready_.wait(lock, [&] { return closed_ || !items_.empty(); });
    return PopLocked();
  }

  // As Pop(), waiting at most `timeout`: nothing when it runs out.
  template <typename Rep, typename Period>
  std::optional<T> PopFor(std::chrono::duration<Rep, Period> timeout) {
    std::unique_lock<std::mutex> lock(mutex_);
    ready_.wait_for(lock, timeout, [&] { return closed_ || !items_.empty(); });
    return PopLocked();
  }

  // Moves every queued item, oldest first, to the end of *out, waiting at most `timeout` for
  // the first one; returns how many were moved.
  template <typename Rep, typename Period>
  size_t PopAllFor(std::deque<T>* out, std::chrono::duration<Rep, Period> timeout) {
    std::unique_lock<std::mutex> lock(mutex_);
    ready_.wait_for(lock, timeout, [&] { return closed_ || !items_.empty(); });
    const size_t n = items_.size();
    for (T& item : items_) out->push_back(std::move(item));
    items_.clear();
    return n;
  }

  // Refuses further pushes and wakes every waiter; the queued items can still be popped.
  void Close() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
    }
    ready_.notify_all();
  }

  // Close() that also drops the queued items (counted); returns how many were dropped.
  size_t CloseAndDiscard() {
    size_t n = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
      n = items_.size();
      dropped_ += static_cast<int64_t>(n);
      items_.clear();
    }
    ready_.notify_all();
    return n;
  }

  size_t size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return items_.size();
  }
  bool closed() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return closed_;
  }
  // Items refused by Push or discarded by CloseAndDiscard, since construction.
  int64_t dropped() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return dropped_;
  }
  size_t capacity() const { return capacity_; }

 private:
  std::optional<T> PopLocked() {
    if (items_.empty()) return std::nullopt;
    std::optional<T> item(std::move(items_.front()));
    items_.pop_front();
    return item;
  }

  const size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<T> items_;
  int64_t dropped_ = 0;
  bool closed_ = false;
};

}  // namespace bdrl
