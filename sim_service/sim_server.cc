#include "sim_service/sim_server.h"

#include <cmath>
#include <stdexcept>

#include "common/clock.h"

namespace bdrl::sim {

SimServer::SimServer(const SimServerOptions& options) : options_(options), action_(kActionDim) {
  if (options.num_envs < 1) throw std::invalid_argument("--envs must be at least 1");
  if (options.id_offset < 0) throw std::invalid_argument("--id-offset must be non-negative");
  slots_.resize(static_cast<size_t>(options.num_envs));
  for (auto& slot : slots_) slot.env = std::make_unique<FetchEnv>(options.task, options.model_dir);
  commands_ = counters_.Register("commands");
  resets_ = counters_.Register("resets");
  steps_ = counters_.Register("steps");
  duplicates_ = counters_.Register("duplicates");
  bad_action_ = counters_.Register("bad_action");
  bad_command_ = counters_.Register("bad_command");
  not_reset_ = counters_.Register("not_reset");
  stale_seq_ = counters_.Register("stale_seq");
  foreign_ = counters_.Register("foreign_env");
  counters_.Register("decode_error");
  counters_.Register("oversized");
  batches_ = counters_.Register("batches");
  bad_batch_ = counters_.Register("bad_batch");
  foreign_run_ = counters_.Register("foreign_run");
  seq_jump_ = counters_.Register("seq_jump");
}

bool SimServer::Accepts(const std::string& run_id) {
  if (options_.run_id.empty() || run_id == options_.run_id) return true;
  counters_.Add(foreign_run_);
  return false;
}

bool SimServer::Serves(int env_id) const {
  return env_id >= options_.id_offset && env_id < options_.id_offset + num_envs();
}

void SimServer::Fail(sim_observation_t* reply, int8_t status, const std::string& error,
                     int counter) {
  reply->status = status;
  reply->error = error;
  counters_.Add(counter);
}

bool SimServer::Handle(const sim_command_t& command, sim_observation_t* reply, sim_state_t* state,
                       bool* has_state) {
  *has_state = false;
  EnvSlot& slot = slots_[static_cast<size_t>(command.env_id - options_.id_offset)];
  const bool same_run = slot.run_id == command.run_id;
  // A lost reply: the client sends the same seq again and gets the same answer.
  if (same_run && slot.has_reply && command.seq == slot.last_seq) {
    *reply = slot.last_reply;
    reply->utime = WallMicros();
    counters_.Add(duplicates_);
    return false;
  }
  counters_.Add(commands_);
  reply->utime = WallMicros();
  reply->run_id = command.run_id;
  reply->seq = command.seq;
  reply->env_id = command.env_id;
  reply->status = sim_observation_t::STATUS_OK;
  reply->error.clear();
  reply->task = slot.env->params().name;
  reply->obs_dim = 0;
  reply->observation.clear();

  if (same_run && command.seq < slot.last_seq) {
    Fail(reply, sim_observation_t::STATUS_STALE_SEQ,
         "seq " + std::to_string(command.seq) + " is older than " + std::to_string(slot.last_seq) +
             " for env " + std::to_string(command.env_id),
         stale_seq_);
    return true;  // not cached: the newest reply stays the one to repeat
  }
  const bool in_window = same_run && slot.last_seq >= 0 && command.seq > slot.last_seq &&
                         command.seq - slot.last_seq <= kSeqWindow;
  if (!in_window && command.seq > WallMicros() + kSeqClockSkewUs) {
    Fail(reply, sim_observation_t::STATUS_BAD_COMMAND,
         "seq " + std::to_string(command.seq) + " jumps too far ahead for env " +
             std::to_string(command.env_id),
         seq_jump_);
    return true;  // not cached and not the slot's newest seq: the run's client goes on
  }

  if (command.command == sim_command_t::COMMAND_RESET && command.grasped &&
      !slot.env->can_start_grasped()) {
    Fail(reply, sim_observation_t::STATUS_BAD_COMMAND,
         std::string(slot.env->params().name) + " (env " + std::to_string(command.env_id) +
             ") cannot start grasped: it needs an object and free fingers",
         bad_command_);
  } else if (command.command == sim_command_t::COMMAND_RESET) {
    slot.env->Reset(static_cast<uint64_t>(command.seed), command.grasped);
    slot.run_id = command.run_id;
    slot.recording = command.record;
    slot.episode = command.episode;
    slot.seed = command.seed;
    slot.u_model = slot.u_aleatoric = slot.u_reward = 0.0f;
    slot.source = sim_command_t::SOURCE_POLICY;
    slot.evaluation = command.evaluation;
    slot.eval_episode = command.eval_episode;
    slot.algorithm = command.algorithm;
    slot.bayes = command.bayes;
    counters_.Add(resets_);
    FillObservation(slot, reply);
  } else if (command.command == sim_command_t::COMMAND_STEP) {
    bool finite =
        command.action_dim == kActionDim && static_cast<int>(command.action.size()) == kActionDim;
    for (int i = 0; finite && i < kActionDim; ++i) {
      finite = std::isfinite(command.action[static_cast<size_t>(i)]);
      action_[static_cast<size_t>(i)] = command.action[static_cast<size_t>(i)];
    }
    if (command.action_dim != kActionDim) {
      Fail(reply, sim_observation_t::STATUS_BAD_ACTION,
           "action_dim is " + std::to_string(command.action_dim) + ", expected 4", bad_action_);
    } else if (!finite) {
      Fail(reply, sim_observation_t::STATUS_BAD_ACTION, "action holds NaN or Inf", bad_action_);
    } else if (!same_run || !slot.env->has_reset()) {
      Fail(reply, sim_observation_t::STATUS_NOT_RESET,
           "env " + std::to_string(command.env_id) + " has no episode for run '" + command.run_id +
               "': send RESET first",
           not_reset_);
    } else {
      const StepResult result = slot.env->Step(action_.data());
      // Labels for the video only: a non-finite one is shown as 0, never propagated.
      const auto label = [](float u) { return std::isfinite(u) ? u : 0.0f; };
      slot.u_model = label(command.u_model);
      slot.u_aleatoric = label(command.u_aleatoric);
      slot.u_reward = label(command.u_reward);
      slot.source = command.source == sim_command_t::SOURCE_BAYES ? sim_command_t::SOURCE_BAYES
                                                                  : sim_command_t::SOURCE_POLICY;
      counters_.Add(steps_);
      FillObservation(slot, reply);
      reply->reward = result.reward;
      reply->success = result.success;
      reply->truncated = result.truncated;
    }
  } else {
    Fail(reply, sim_observation_t::STATUS_BAD_COMMAND,
         "unknown command code " + std::to_string(command.command), bad_command_);
  }

  if (reply->status == sim_observation_t::STATUS_OK && slot.recording) {
    FillState(slot, state);
    *has_state = true;
  }
  if (same_run || command.command == sim_command_t::COMMAND_RESET) {
    slot.last_seq = command.seq;
    slot.last_reply = *reply;
    slot.has_reply = true;
  }
  return true;
}

bool SimServer::HandleBatch(const sim_batch_command_t& batch, sim_batch_observation_t* reply,
                            std::vector<sim_state_t>* states, int* num_states) {
  reply->num_observations = 0;
  *num_states = 0;
  const size_t count = batch.commands.size();
  bool consistent = batch.num_commands >= 1 && batch.num_commands <= kMaxBatchCommands &&
                    static_cast<size_t>(batch.num_commands) == count;
  for (size_t i = 0; consistent && i < count; ++i) {
    consistent = batch.commands[i].run_id == batch.run_id;
  }
  if (!consistent) {
    counters_.Add(bad_batch_);
    return false;
  }
  counters_.Add(batches_);
  reply->utime = WallMicros();
  reply->run_id = batch.run_id;
  size_t replies = 0;
  size_t recorded = 0;
  for (const sim_command_t& command : batch.commands) {
    if (!Serves(command.env_id)) {
      counters_.Add(foreign_);
      continue;
    }
    if (reply->observations.size() <= replies) reply->observations.resize(replies + 1);
    if (states->size() <= recorded) states->resize(recorded + 1);
    bool has_state = false;
    Handle(command, &reply->observations[replies], &(*states)[recorded], &has_state);
    ++replies;
    if (has_state) ++recorded;
  }
  reply->num_observations = static_cast<int32_t>(replies);
  *num_states = static_cast<int>(recorded);
  return true;
}

void SimServer::FillObservation(const EnvSlot& slot, sim_observation_t* reply) const {
  const FetchEnv& env = *slot.env;
  reply->step = env.elapsed_steps();
  reply->sim_time = env.sim_time();
  reply->obs_dim = env.observation_dim();
  reply->observation = env.observation();
  for (int i = 0; i < 3; ++i) {
    reply->achieved_goal[i] = env.achieved_goal()[static_cast<size_t>(i)];
    reply->desired_goal[i] = env.desired_goal()[static_cast<size_t>(i)];
  }
  reply->reward = 0.0;
  reply->success = IsSuccess(env.achieved_goal().data(), env.desired_goal().data());
  reply->truncated = false;
}

void SimServer::FillState(const EnvSlot& slot, sim_state_t* state) const {
  const FetchEnv& env = *slot.env;
  state->utime = WallMicros();
  state->run_id = slot.run_id;
  state->env_id =
      static_cast<int32_t>(options_.id_offset) + static_cast<int32_t>(&slot - slots_.data());
  state->episode = slot.episode;
  state->seed = slot.seed;
  state->task = env.params().name;
  state->step = env.elapsed_steps();
  state->last = env.elapsed_steps() >= kMaxEpisodeSteps;
  state->sim_time = env.sim_time();
  state->nq = env.nq();
  state->qpos.resize(static_cast<size_t>(env.nq()));
  env.GetQpos(state->qpos.data());
  for (int i = 0; i < 3; ++i) state->desired_goal[i] = env.desired_goal()[static_cast<size_t>(i)];
  state->reward = env.elapsed_steps() == 0
                      ? 0.0
                      : ComputeReward(env.achieved_goal().data(), env.desired_goal().data());
  state->success = IsSuccess(env.achieved_goal().data(), env.desired_goal().data());
  state->u_model = slot.u_model;
  state->u_aleatoric = slot.u_aleatoric;
  state->u_reward = slot.u_reward;
  state->source = slot.source;
  state->evaluation = slot.evaluation;
  state->eval_episode = slot.eval_episode;
  state->algorithm = slot.algorithm;
  state->bayes = slot.bayes;
}

}  // namespace bdrl::sim
