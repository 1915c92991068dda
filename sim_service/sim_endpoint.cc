#include "sim_service/sim_endpoint.h"

#include <spdlog/spdlog.h>

#include "lcmtypes/lcm_validate.h"

namespace bdrl::sim {

SimEndpoint::SimEndpoint(SimServer& server, LcmBus& bus) : server_(server), bus_(bus) {
  subscriptions_.push_back(bus_.SubscribeRaw(
      kSimCommandChannel,
      [this](const std::string&, const void* data, int size) { OnCommand(data, size); }));
  subscriptions_.push_back(bus_.SubscribeRaw(
      kSimCommandBatchChannel,
      [this](const std::string&, const void* data, int size) { OnBatch(data, size); }));
}

SimEndpoint::~SimEndpoint() {
  for (const int id : subscriptions_) bus_.Unsubscribe(id);
}

void SimEndpoint::LogDrop(const char* reason, const char* channel, int size) {
  if (drops_logged_++ < 10) spdlog::warn("dropped a {} {} of {} bytes", reason, channel, size);
}

void SimEndpoint::Drop(const char* counter, const char* channel, int size) {
  server_.CountDrop(counter);
  LogDrop(counter, channel, size);
}

void SimEndpoint::OnCommand(const void* data, int size) {
  const WireStatus status = CheckCommandWire(data, size);
  if (status == WireStatus::kOversized) return Drop("oversized", kSimCommandChannel, size);
  if (status != WireStatus::kOk || !DecodeLcm(data, static_cast<size_t>(size), &command_).ok()) {
    return Drop("decode_error", kSimCommandChannel, size);
  }
  if (!server_.Accepts(command_.run_id)) return;  // another run's command: no reply
  if (!server_.Serves(command_.env_id)) {
    server_.CountForeign();
    return;
  }
  bool has_state = false;
  server_.Handle(command_, &reply_, &state_, &has_state);
  if (reply_.status != sim_observation_t::STATUS_OK) {
    spdlog::debug("env {} seq {}: {}", command_.env_id, command_.seq, reply_.error);
  }
  bus_.Publish(observation_channel_, reply_);
  if (has_state) bus_.Publish(state_channel_, state_);
}

void SimEndpoint::OnBatch(const void* data, int size) {
  const WireStatus status = CheckBatchCommandWire(data, size);
  if (status == WireStatus::kOversized) return Drop("oversized", kSimCommandBatchChannel, size);
  if (status == WireStatus::kWrongType) return Drop("decode_error", kSimCommandBatchChannel, size);
  if (status != WireStatus::kOk || !DecodeLcm(data, static_cast<size_t>(size), &batch_).ok()) {
    return Drop("bad_batch", kSimCommandBatchChannel, size);
  }
  if (!server_.Accepts(batch_.run_id)) return;  // another run's batch: no reply
  int num_states = 0;
  if (!server_.HandleBatch(batch_, &batch_reply_, &states_, &num_states)) {
    return LogDrop("bad_batch", kSimCommandBatchChannel, size);  // counted by the server
  }
  for (int i = 0; i < batch_reply_.num_observations; ++i) {
    const sim_observation_t& reply = batch_reply_.observations[static_cast<size_t>(i)];
    if (reply.status != sim_observation_t::STATUS_OK) {
      spdlog::debug("env {} seq {}: {}", reply.env_id, reply.seq, reply.error);
    }
  }
  PublishBatchReply();
  for (int i = 0; i < num_states; ++i) {
    bus_.Publish(state_channel_, states_[static_cast<size_t>(i)]);
  }
}

void SimEndpoint::PublishBatchReply() {
  if (batch_reply_.num_observations == 0) return;  // every command was for another process
  if (batch_reply_.getEncodedSize() <= kMaxMessageBytes) {
    bus_.Publish(batch_reply_channel_, batch_reply_);
    return;
  }
  // Rare (long run ids repeated in error texts): split, so that every message stays under 64 KB.
  part_.utime = batch_reply_.utime;
  part_.run_id = batch_reply_.run_id;
  part_.num_observations = 0;
  part_.observations.clear();
  const int header_size = part_.getEncodedSize();
  int part_size = header_size;
  const auto flush = [&] {
    part_.num_observations = static_cast<int32_t>(part_.observations.size());
    bus_.Publish(batch_reply_channel_, part_);
    part_.observations.clear();
    part_size = header_size;
  };
  for (int i = 0; i < batch_reply_.num_observations; ++i) {
    const sim_observation_t& reply = batch_reply_.observations[static_cast<size_t>(i)];
    const int reply_size = reply.getEncodedSize() - 8;  // nested: no fingerprint
    if (!part_.observations.empty() && part_size + reply_size > kMaxMessageBytes) flush();
    part_.observations.push_back(reply);
    part_size += reply_size;
  }
  flush();
}

}  // namespace bdrl::sim
