#include "sim_service/sim_client.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <utility>

#include "bdrl/heartbeat_t.hpp"
#include "common/clock.h"
#include "common/heartbeat.h"
#include "common/signals.h"
#include "lcmtypes/lcm_validate.h"
#include "sim_service/fetch_env.h"
#include "sim_service/sim_server.h"

namespace bdrl::sim {

SimClient::SimClient(LcmBus& bus, std::string run_id, std::vector<int> env_ids,
                     SimClientOptions options)
    : bus_(bus),
      run_id_(std::move(run_id)),
      env_ids_(std::move(env_ids)),
      options_(options),
      // Sequence numbers start at the wall clock (us), so a restarted client of the same run
      // (--resume) keeps moving forward and is never mistaken for stale duplicates.
      next_seq_(env_ids_.size(), WallMicros()),
      commands_(env_ids_.size()),
      replies_(env_ids_.size()),
      received_(env_ids_.size(), 1) {
  if (env_ids_.empty()) throw std::invalid_argument("SimClient needs at least one env id");
  for (auto& command : commands_) {
    command.run_id = run_id_;
    command.action.assign(kActionDim, 0.0);
  }
  // As many commands per batch as fit in one message with this run id (64 unless it is long).
  batch_.run_id = run_id_;
  batch_.num_commands = 0;
  const int command_size = commands_[0].getEncodedSize() - 8;  // nested: no fingerprint
  const int room = (kMaxMessageBytes - batch_.getEncodedSize()) / command_size;
  batch_capacity_ = std::clamp(std::min(room, num_envs()), 1, kMaxBatchCommands);
  // Full size for good: PublishBatch sets num_commands, and encode reads only that many.
  batch_.commands.resize(static_cast<size_t>(batch_capacity_), commands_[0]);
  subscriptions_.push_back(bus_.Subscribe<sim_observation_t>(
      kSimObservationChannel,
      [this](const std::string&, const sim_observation_t& reply) { OnReply(reply); }));
  subscriptions_.push_back(bus_.SubscribeRaw(
      kSimObservationBatchChannel,
      [this](const std::string&, const void* data, int size) { OnBatchReply(data, size); }));
}

SimClient::~SimClient() {
  for (const int id : subscriptions_) bus_.Unsubscribe(id);
}

void SimClient::OnReply(const sim_observation_t& reply) {
  if (reply.run_id != run_id_) return;  // another run on the same network
  for (size_t i = 0; i < env_ids_.size(); ++i) {
    if (env_ids_[i] != reply.env_id) continue;
    if (received_[i] || reply.seq != commands_[i].seq) {
      ++ignored_;  // a late duplicate of an answered command
      return;
    }
    replies_[i] = reply;
    received_[i] = 1;
    --pending_;
    return;
  }
}

void SimClient::OnBatchReply(const void* data, int size) {
  // Validated before decoding, which would size the arrays from the counts in the bytes. An
  // invalid reply is dropped, as on SIM_OBSERVATION: the retransmission recovers.
  const int count = PeekBatchObservationCount(data, size);
  if (count < 1 || count > kMaxBatchCommands ||
      !DecodeLcm(data, static_cast<size_t>(size), &batch_reply_).ok()) {
    return;
  }
  if (batch_reply_.run_id != run_id_) return;  // another run on the same network
  for (const sim_observation_t& reply : batch_reply_.observations) OnReply(reply);
}

void SimClient::PublishBatch(int count) {
  batch_.utime = WallMicros();
  batch_.num_commands = count;
  bus_.Publish(batch_channel_, batch_);
}

void SimClient::PublishPending(bool batched, bool retransmit) {
  int in_batch = 0;
  for (size_t i = 0; i < commands_.size(); ++i) {
    if (received_[i]) continue;
    if (retransmit) ++retransmits_;
    if (!batched) {
      bus_.Publish(command_channel_, commands_[i]);
      continue;
    }
    batch_.commands[static_cast<size_t>(in_batch++)] = commands_[i];  // reuses the buffers
    if (in_batch == batch_capacity_) {
      PublishBatch(in_batch);
      in_batch = 0;
    }
  }
  if (in_batch > 0) PublishBatch(in_batch);
}

void SimClient::WaitUntil(double deadline) {
  while (pending_ > 0) {
    const double left_ms = (deadline - MonotonicSeconds()) * 1e3;
    if (left_ms <= 0) break;
    bus_.Handle(static_cast<int>(std::max(1.0, left_ms)));
  }
}

bool SimClient::WaitOutOutage(bool batched, double since) {
  int first = 0;
  while (first < num_envs() && received_[static_cast<size_t>(first)]) ++first;
  const double start = MonotonicSeconds(), until = start + options_.outage_wait_s;
  waiting_ = true;  // before the count: a beat that shows the outage shows the wait too
  ++outages_;
  spdlog::warn(
      "bdrl-sim has not answered env {} for {:.1f} s ({} attempts): waiting up to {:.0f} s more "
      "for it to come back or be restarted",
      env_ids_[static_cast<size_t>(first)], start - since, options_.max_attempts,
      options_.outage_wait_s);
  double next_note = start + 10.0;
  while (pending_ > 0 && !StopRequested()) {
    const double now = MonotonicSeconds();
    if (now >= until) break;
    if (now >= next_note) {
      spdlog::warn("still waiting for bdrl-sim: {:.0f} s of {:.0f}", now - start,
                   options_.outage_wait_s);
      next_note += 10.0;
    }
    // Once a second: a stopped bdrl-sim finds no long backlog of copies when it continues.
    PublishPending(batched, true);
    WaitUntil(std::min(until, now + 1.0));
  }
  waiting_ = false;
  if (pending_ == 0) {
    spdlog::info("bdrl-sim answered again after {:.1f} s", MonotonicSeconds() - since);
    return true;
  }
  return false;
}

void SimClient::SendAndWait(bool batched) {
  for (size_t i = 0; i < commands_.size(); ++i) {
    commands_[i].utime = WallMicros();
    commands_[i].env_id = env_ids_[i];
    commands_[i].seq = next_seq_[i]++;
    received_[i] = 0;
  }
  pending_ = num_envs();
  const double since = MonotonicSeconds();
  for (int attempt = 0; attempt < options_.max_attempts; ++attempt) {
    PublishPending(batched, attempt > 0);
    WaitUntil(MonotonicSeconds() + options_.attempt_timeout_ms * 1e-3);
    if (pending_ == 0) return;
  }
  if (options_.outage_wait_s > 0 && WaitOutOutage(batched, since)) return;
  for (size_t i = 0; i < commands_.size(); ++i) {
    if (received_[i]) continue;
    char waited[96] = "";
    if (options_.outage_wait_s > 0) {
      std::snprintf(waited, sizeof waited, " and %.0f s more waiting for it to come back%s",
                    options_.outage_wait_s, StopRequested() ? " (cut short by a stop signal)" : "");
    }
    throw SimTimeoutError("bdrl-sim did not answer env " + std::to_string(env_ids_[i]) + " (seq " +
                              std::to_string(commands_[i].seq) + ") after " +
                              std::to_string(options_.max_attempts) + " attempts of " +
                              std::to_string(options_.attempt_timeout_ms) + " ms" + waited +
                              "; is a bdrl-sim serving that id running on " + bus_.url() + "?",
                          env_ids_[i]);
  }
}

void SimClient::Reset(const std::vector<int64_t>& seeds, bool record, int64_t episode,
                      const std::vector<uint8_t>& grasped) {
  if (seeds.size() != env_ids_.size()) throw std::invalid_argument("Reset: one seed per env");
  if (!grasped.empty() && grasped.size() != env_ids_.size()) {
    throw std::invalid_argument("Reset: one grasped flag per env");
  }
  for (size_t i = 0; i < commands_.size(); ++i) {
    commands_[i].command = sim_command_t::COMMAND_RESET;
    commands_[i].seed = seeds[i];
    commands_[i].grasped = !grasped.empty() && grasped[i] != 0;
    commands_[i].record = record;
    commands_[i].episode = episode;
    commands_[i].evaluation = label_evaluation_;
    commands_[i].eval_episode = label_eval_episode_ + static_cast<int32_t>(i);
    commands_[i].algorithm = label_algorithm_;
    commands_[i].bayes = label_bayes_;
    commands_[i].action_dim = 0;
    commands_[i].action.clear();
  }
  SendAndWait(options_.batch);
}

void SimClient::SetRecordLabel(int32_t evaluation, int32_t eval_episode,
                               const std::string& algorithm, bool bayes) {
  label_evaluation_ = evaluation;
  label_eval_episode_ = eval_episode;
  label_algorithm_ = algorithm;
  label_bayes_ = bayes;
}

void SimClient::Step(const double* actions, const float* uncertainty, const int8_t* source) {
  for (size_t i = 0; i < commands_.size(); ++i) {
    commands_[i].command = sim_command_t::COMMAND_STEP;
    commands_[i].source = source ? source[i] : sim_command_t::SOURCE_POLICY;
    commands_[i].u_model = uncertainty ? uncertainty[3 * i] : 0.0f;
    commands_[i].u_aleatoric = uncertainty ? uncertainty[3 * i + 1] : 0.0f;
    commands_[i].u_reward = uncertainty ? uncertainty[3 * i + 2] : 0.0f;
    commands_[i].action_dim = kActionDim;
    commands_[i].action.assign(actions + i * kActionDim, actions + (i + 1) * kActionDim);
  }
  SendAndWait(options_.batch);
}

void SimClient::Exchange(std::vector<sim_command_t>& commands) {
  if (commands.size() != env_ids_.size()) throw std::invalid_argument("Exchange: one per env");
  for (size_t i = 0; i < commands.size(); ++i) {
    commands_[i] = commands[i];
    commands_[i].run_id = run_id_;
  }
  SendAndWait(false);
}

void SimClient::CheckOk() const {
  for (const auto& reply : replies_) {
    if (reply.status != sim_observation_t::STATUS_OK) {
      throw std::runtime_error("bdrl-sim env " + std::to_string(reply.env_id) + ": " + reply.error);
    }
  }
}

bool WaitForHeartbeat(LcmBus& bus, const std::string& service, double timeout_s) {
  bool seen = false;
  const int id = bus.Subscribe<heartbeat_t>(kHeartbeatChannel,
                                            [&](const std::string&, const heartbeat_t& beat) {
                                              if (beat.service == service) seen = true;
                                            });
  const double deadline = MonotonicSeconds() + timeout_s;
  while (!seen && MonotonicSeconds() < deadline) bus.Handle(50);
  bus.Unsubscribe(id);
  return seen;
}

}  // namespace bdrl::sim
