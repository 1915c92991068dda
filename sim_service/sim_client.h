// SimClient: drives env instances served by any bdrl-sim processes, in lockstep, over LCM.
// Every command carries a per-env sequence number; a missing reply is retransmitted with the
// same seq (the server answers from its cache), and after the last attempt the client throws
// SimTimeoutError naming the env id. With outage_wait_s the client first waits that much longer
// for a bdrl-sim that stopped answering (hung, or killed and being restarted by bdrl-launch),
// logging that it waits. Reset and Step send the commands of one attempt as one
// SIM_COMMAND_BATCH (up to 64 per message), so a step of N envs costs one message per bdrl-sim.
#pragma once

#include <atomic>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "bdrl/sim_batch_command_t.hpp"
#include "bdrl/sim_batch_observation_t.hpp"
#include "bdrl/sim_command_t.hpp"
#include "bdrl/sim_observation_t.hpp"
#include "common/lcm_bus.h"
#include "sim_service/sim_protocol.h"

namespace bdrl::sim {

struct SimClientOptions {
  int attempt_timeout_ms = 100;  // wait per attempt before retransmitting
  int max_attempts = 30;         // then the outage wait, or SimTimeoutError (3 s by default)
  bool batch = true;             // false: Reset and Step send one SIM_COMMAND per env
  // After the attempts, wait this much longer for an unanswering bdrl-sim, retransmitting once
  // a second, before SimTimeoutError: as long as bdrl-launch may take to kill a hung bdrl-sim and
  // start a new one (its hang timeout + restart delay + the new one's start). 0: no wait.
  double outage_wait_s = 0.0;
};

class SimTimeoutError : public std::runtime_error {
 public:
  SimTimeoutError(const std::string& what, int env_id)
      : std::runtime_error(what), env_id_(env_id) {}
  int env_id() const { return env_id_; }

 private:
  int env_id_;
};

class SimClient {
 public:
  SimClient(LcmBus& bus, std::string run_id, std::vector<int> env_ids,
            SimClientOptions options = {});
  ~SimClient();
  SimClient(const SimClient&) = delete;
  SimClient& operator=(const SimClient&) = delete;

  int num_envs() const { return static_cast<int>(env_ids_.size()); }
  int env_id(int index) const { return env_ids_[static_cast<size_t>(index)]; }
  const std::string& run_id() const { return run_id_; }

  // Resets every env, env i with seeds[i]. `record` streams the episodes on SIM_STATE.
  // grasped: empty, or one flag per env asking for the grasped start (PickAndPlace only).
  void Reset(const std::vector<int64_t>& seeds, bool record = false, int64_t episode = 0,
             const std::vector<uint8_t>& grasped = {});
  // Labels that the following Resets send (sim_command_t's RESET labels): env i's episode is
  // episode eval_episode + i of the evaluation.
  void SetRecordLabel(int32_t evaluation, int32_t eval_episode, const std::string& algorithm,
                      bool bayes);
  // Steps every env; `actions` holds num_envs rows of 4 values. `uncertainty` (optional,
  // num_envs rows of U_model, U_aleatoric, U_reward) and `source` (optional, num_envs
  // SOURCE_* values) travel with the command to SIM_STATE.
  void Step(const double* actions, const float* uncertainty = nullptr,
            const int8_t* source = nullptr);
  // Sends one raw command per env, each as a lone SIM_COMMAND (tests use this to send bad
  // input), and waits for the replies.
  void Exchange(std::vector<sim_command_t>& commands);

  // The newest reply of env `index` (check status: error replies are returned, not thrown).
  const sim_observation_t& observation(int index) const {
    return replies_[static_cast<size_t>(index)];
  }
  // Throws std::runtime_error with the server's message if any reply is an error.
  void CheckOk() const;

  int64_t retransmits() const { return retransmits_; }  // commands sent again
  int64_t ignored_replies() const { return ignored_; }
  // Outage waits begun (the attempts ran out and outage_wait_s was set), and whether one is
  // under way now; safe to read from another thread (the agent's heartbeat).
  int64_t outages() const { return outages_.load(); }
  bool waiting() const { return waiting_.load(); }

 private:
  void OnReply(const sim_observation_t& reply);
  void OnBatchReply(const void* data, int size);
  void SendAndWait(bool batched);
  // Handles replies until every command is answered or `deadline` (monotonic seconds) passes.
  void WaitUntil(double deadline);
  // The outage wait (outage_wait_s); true when every command was answered within it.
  bool WaitOutOutage(bool batched, double since);
  // Sends every unanswered command: in batches of at most batch_capacity_, or one by one.
  void PublishPending(bool batched, bool retransmit);
  void PublishBatch(int count);

  LcmBus& bus_;
  std::string run_id_;
  std::vector<int> env_ids_;
  SimClientOptions options_;
  int32_t label_evaluation_ = 0, label_eval_episode_ = 0;  // SetRecordLabel
  std::string label_algorithm_;
  bool label_bayes_ = false;
  // Built once: Publish takes a std::string, and the batch name is too long for the
  // short-string buffer, so a per-message conversion would allocate.
  const std::string command_channel_ = kSimCommandChannel;
  const std::string batch_channel_ = kSimCommandBatchChannel;
  std::vector<int64_t> next_seq_;
  std::vector<sim_command_t> commands_;
  std::vector<sim_observation_t> replies_;
  std::vector<char> received_;
  // Send and decode buffers of the batch path, reused for every message.
  sim_batch_command_t batch_;
  sim_batch_observation_t batch_reply_;
  int batch_capacity_ = 1;  // commands per batch: at most kMaxBatchCommands, and under 64 KB
  std::vector<int> subscriptions_;
  int pending_ = 0;
  int64_t retransmits_ = 0;
  int64_t ignored_ = 0;
  std::atomic<int64_t> outages_{0};
  std::atomic<bool> waiting_{false};
};

// Waits until a heartbeat of `service` (optionally of `run_id`) arrives; false on timeout.
bool WaitForHeartbeat(LcmBus& bus, const std::string& service, double timeout_s);

}  // namespace bdrl::sim
