// SimServer: bdrl-sim's logic without LCM. Serves env ids [id_offset, id_offset + num_envs)
// of one task. Each command gets exactly one reply, whether it comes alone or in a batch; a
// repeated (run_id, env_id, seq) gets the cached reply and never steps twice; bad input gets an
// error reply and a counter.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "bdrl/sim_batch_command_t.hpp"
#include "bdrl/sim_batch_observation_t.hpp"
#include "bdrl/sim_command_t.hpp"
#include "bdrl/sim_observation_t.hpp"
#include "bdrl/sim_state_t.hpp"
#include "common/counters.h"
#include "sim_service/fetch_env.h"
#include "sim_service/sim_protocol.h"

namespace bdrl::sim {

struct SimServerOptions {
  TaskId task = TaskId::kReach;
  int num_envs = 1;
  int id_offset = 0;
  std::string model_dir = DefaultModelDir();
  // Serve only this run's commands ("" = any run): two runs on one LCM URL then never step each
  // other's envs. Commands and batches of another run get no reply and count as foreign_run.
  std::string run_id;
};

// How far a command's seq may run ahead: within kSeqWindow of the newest seq answered for its
// run and env, or (a restarted client, whose seqs start at its wall clock in microseconds) not
// beyond this host's wall clock plus kSeqClockSkewUs. A seq beyond both (a forged
// INT64_MAX, which would make every later command stale) is answered STATUS_BAD_COMMAND,
// counted as seq_jump and changes nothing.
inline constexpr int64_t kSeqWindow = int64_t{1} << 20;
inline constexpr int64_t kSeqClockSkewUs = int64_t{1} << 26;  // about 67 s between hosts

class SimServer {
 public:
  explicit SimServer(const SimServerOptions& options);

  bool Serves(int env_id) const;
  // The command's run is the one this server serves (options.run_id, or any when empty); if
  // not, counts it as foreign_run.
  bool Accepts(const std::string& run_id);
  // Handles one command for an env this server serves (Serves() must be true). Writes the
  // reply; when the episode is recorded and the env moved, also writes `state` and sets
  // *has_state. Returns false when the command was a duplicate answered from the cache.
  bool Handle(const sim_command_t& command, sim_observation_t* reply, sim_state_t* state,
              bool* has_state);
  // Handles a batch: each command for a served env exactly as Handle() would, in order; the
  // others are counted as foreign. Replies go to reply->observations[0, num_observations) and
  // the states of recorded episodes to (*states)[0, *num_states). Both vectors only grow, so
  // their elements' buffers are reused from batch to batch. Returns false, handling nothing,
  // for a malformed batch (num_commands not the array's length or not in 1..kMaxBatchCommands,
  // a command of another run than the batch), which is counted as bad_batch.
  bool HandleBatch(const sim_batch_command_t& batch, sim_batch_observation_t* reply,
                   std::vector<sim_state_t>* states, int* num_states);

  // Counts a message that could not be decoded, was oversized or was a malformed batch (the
  // wire layer's drops).
  void CountDrop(const std::string& counter) { counters_.Add(counter); }
  // Counts a command for an env id another process serves.
  void CountForeign() { counters_.Add(foreign_); }

  const CounterSet& counters() const { return counters_; }
  int64_t total_steps() const { return counters_.Get(steps_); }
  int num_envs() const { return static_cast<int>(slots_.size()); }
  int id_offset() const { return options_.id_offset; }
  const SimServerOptions& options() const { return options_; }

 private:
  struct EnvSlot {
    std::unique_ptr<FetchEnv> env;
    std::string run_id;     // client run that owns the current episode
    int64_t last_seq = -1;  // newest seq answered for run_id
    bool has_reply = false;
    sim_observation_t last_reply;
    bool recording = false;
    int64_t episode = 0;
    int64_t seed = 0;
    float u_model = 0, u_aleatoric = 0, u_reward = 0;  // of the last step's action
    int8_t source = 0;                                 // of the last step's action
    int32_t evaluation = 0, eval_episode = 0;          // RESET labels, echoed on SIM_STATE
    std::string algorithm;
    bool bayes = false;
  };

  void FillObservation(const EnvSlot& slot, sim_observation_t* reply) const;
  void FillState(const EnvSlot& slot, sim_state_t* state) const;
  void Fail(sim_observation_t* reply, int8_t status, const std::string& error, int counter);

  SimServerOptions options_;
  std::vector<EnvSlot> slots_;
  std::vector<double> action_;
  CounterSet counters_;
  int commands_, resets_, steps_, duplicates_, bad_action_, bad_command_, not_reset_, stale_seq_,
      foreign_, batches_, bad_batch_, foreign_run_, seq_jump_;
};

}  // namespace bdrl::sim
