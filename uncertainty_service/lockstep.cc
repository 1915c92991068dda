#include "uncertainty_service/lockstep.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "common/clock.h"

namespace bdrl::uncertainty {
namespace {

constexpr size_t kMaxSnapshots = 64;  // memory bound; a normal run keeps two or three

}  // namespace

LockstepService::LockstepService(UncertaintyServer& server, const LockstepConfig& config)
    : server_(server), config_(config), initial_(server.Snapshot(kUnset)) {
  if (!(config.updates_per_episode > 0.0) || !std::isfinite(config.updates_per_episode)) {
    throw std::invalid_argument("lockstep: updates_per_episode must be > 0");
  }
  if (!(config.gap_s >= 0.0) || !(config.wait_s >= 0.0) || config.max_buffered < 1) {
    throw std::invalid_argument("lockstep: gap_s and wait_s must be >= 0, max_buffered >= 1");
  }
  gaps_ = server_.RegisterCounter("lockstep_gaps");
  late_ = server_.RegisterCounter("lockstep_late");
  dropped_ = server_.RegisterCounter("lockstep_dropped");
}

void LockstepService::Offer(const episode_data_t& episode) {
  const std::string& run = server_.config().run_id;
  if (!run.empty() && episode.run_id != run) {
    std::string error;
    server_.AddEpisode(episode, &error);  // refuses it and counts it as foreign
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (next_ == kUnset && episode.episode >= 0) start_ = next_ = episode.episode;
    if (episode.episode < 0 || episode.episode < next_ || Has(episode.episode) ||
        buffered_.size() >= config_.max_buffered) {
      server_.Count(dropped_);  // a repeat, one whose turn has passed, or no room
      return;
    }
    buffered_.emplace(episode.episode, episode);
    ++events_;
  }
  work_cv_.notify_all();
}

UncertaintyServer::Outcome LockstepService::HandleRequest(const uncertainty_request_t& request,
                                                          const uncertainty_reply_t** reply) {
  const std::string& run = server_.config().run_id;
  std::string error;
  std::unique_lock<std::mutex> lock(mutex_);
  const bool repeat = request.run_id == last_run_ && request.seq <= last_seq_;
  if ((!run.empty() && request.run_id != run) || repeat || !server_.Validate(request, &error)) {
    return server_.HandleRequest(request, reply);  // foreign, a retransmission, or an error reply
  }
  // The batch before this one: its episodes came a whole batch ago (see the header).
  const int64_t key = request.episode - request.num_envs;
  if (next_ == kUnset) start_ = next_ = request.episode;
  batch_envs_ = request.num_envs;
  needed_ = std::max(needed_, key);  // kUnset is the lowest int64
  ++events_;
  work_cv_.notify_all();
  const auto ready = [&] { return stop_ || key < start_ || published_ >= key; };
  snapshot_cv_.wait_for(lock, std::chrono::duration<double>(config_.wait_s), ready);
  const WeightSnapshot* weights = &initial_;
  if (key >= start_) {
    const auto it = snapshots_.find(key);
    if (it != snapshots_.end()) {
      weights = &it->second;
    } else {
      server_.Count(late_);  // not ready in time (or never kept): the latest weights kept
      if (!snapshots_.empty()) weights = &snapshots_.rbegin()->second;
    }
  }
  last_run_ = request.run_id;
  last_seq_ = request.seq;
  // Answered under mutex_, so the training thread cannot drop `weights` meanwhile; it only
  // waits here at an episode boundary, never in an update.
  return server_.HandleRequest(request, reply, weights, answered_++);
}

void LockstepService::Publish(int64_t key) {
  published_ = key;
  // Requests ask for keys start_ + j n only (the agent's episode count moves by n a batch).
  if (batch_envs_ > 0 && (key - start_) % batch_envs_ != 0) return;
  snapshots_.insert_or_assign(key, server_.Snapshot(key));
  while (snapshots_.size() > 1 &&
         (snapshots_.begin()->first < needed_ || snapshots_.size() > kMaxSnapshots)) {
    snapshots_.erase(snapshots_.begin());
  }
}

bool LockstepService::Work() {
  std::unique_lock<std::mutex> lock(mutex_);
  seen_events_ = events_;  // WaitForWork returns at once on anything newer
  if (stop_ || next_ == kUnset) return false;
  // 1. The whole budget of the episodes ingested so far.
  const double owed = std::floor(config_.updates_per_episode * static_cast<double>(ingested_));
  if (server_.CanTrain() && static_cast<double>(updates_) < owed) {
    lock.unlock();
    server_.Train(/*sync_serving=*/false);
    lock.lock();
    ++updates_;
    return true;
  }
  // 2. Snapshot next_ once it is known to be wanted: its episode is here or a request needs it.
  if (published_ < next_ && (Has(next_) || needed_ >= next_)) {
    Publish(next_);
    lock.unlock();
    snapshot_cv_.notify_all();
    return true;
  }
  // 3. Ingest the next episode.
  if (const auto it = buffered_.find(next_); it != buffered_.end()) {
    const episode_data_t episode = std::move(it->second);
    buffered_.erase(it);
    ++next_;
    waiting_since_ = -1.0;
    Ingest(lock, episode);
    return true;
  }
  // 4. A gap: next_ should exist (a later episode is here, or a request needs a later key) but
  // has not come. Skip it after gap_s.
  const bool expected = !buffered_.empty() || needed_ > next_;
  if (!expected) return false;
  const double now = MonotonicSeconds();
  if (waiting_since_ < 0.0) waiting_since_ = now;
  if (now - waiting_since_ < config_.gap_s) return false;
  server_.Count(gaps_);
  ++next_;
  waiting_since_ = -1.0;
  return true;
}

void LockstepService::WaitForWork(double timeout_s) {
  std::unique_lock<std::mutex> lock(mutex_);
  work_cv_.wait_for(lock, std::chrono::duration<double>(timeout_s),
                    [&] { return stop_ || events_ != seen_events_; });
}

void LockstepService::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
    ++events_;
  }
  work_cv_.notify_all();
  snapshot_cv_.notify_all();
}

bool LockstepService::Ingest(std::unique_lock<std::mutex>& lock, const episode_data_t& episode) {
  lock.unlock();
  std::string error;  // the server counts what it drops
  const bool added = server_.AddEpisode(episode, &error);
  lock.lock();
  if (added) ++ingested_;
  return added;
}

int LockstepService::IngestHeld() {
  std::unique_lock<std::mutex> lock(mutex_);
  std::map<int64_t, episode_data_t> held;
  held.swap(buffered_);
  if (!held.empty()) next_ = held.rbegin()->first + 1;
  int added = 0;
  for (const auto& [index, episode] : held) added += Ingest(lock, episode) ? 1 : 0;
  return added;
}

int64_t LockstepService::next_episode() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return next_;
}

int64_t LockstepService::updates() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return updates_;
}

}  // namespace bdrl::uncertainty
