#include "agent_service/agent_run.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <memory>
#include <mutex>
#include <numeric>
#include <thread>
#include <vector>

#include "agent_service/bayes_resync.h"
#include "agent_service/env_adapters.h"
#include "agent_service/record_outbox.h"
#include "agent_service/run_summary.h"
#include "bdrl/heartbeat_t.hpp"
#include "bdrl/record_ack_t.hpp"
#include "common/clock.h"
#include "common/heartbeat.h"
#include "common/lcm_bus.h"
#include "common/run_identity.h"
#include "common/signals.h"
#include "uncertainty_service/uncertainty_client.h"
#include "uncertainty_service/uncertainty_protocol.h"

namespace bdrl::agent {
namespace {

constexpr const char* kRecordAckChannel = "RECORD_ACK";  // logger/record_ledger.h

template <typename Msg>
std::vector<uint8_t> Encode(const Msg& msg) {
  std::vector<uint8_t> bytes(static_cast<size_t>(msg.getEncodedSize()));
  if (msg.encode(bytes.data(), 0, static_cast<int>(bytes.size())) !=
      static_cast<int>(bytes.size())) {
    throw std::runtime_error(std::string("cannot encode ") + Msg::getTypeName());
  }
  return bytes;
}

// Publishes what the trainer produces; counts for the heartbeat. The records (summaries and
// evaluation results) also go into the outbox until bdrl-logger acknowledges them.
class LcmObserver : public TrainerObserver {
 public:
  explicit LcmObserver(LcmBus& bus) : bus_(bus) {}
  void OnEpisode(const episode_summary_t& s, const episode_data_t* d) override {
    PublishRecord("AGENT_EPISODE", s.record, Encode(s));
    std::vector<uint8_t> data;
    if (d != nullptr) {
      data = Encode(*d);
      bus_.PublishRaw("AGENT_EPISODE_DATA", data.data(), static_cast<int>(data.size()));
    }
    std::lock_guard<std::mutex> lock(mutex);
    // Kept for a restarted bdrl-uncertainty (its training episodes only).
    if (resync && d != nullptr && !s.evaluation)
      resync->Keep(d->episode, std::move(data), MonotonicSeconds());
    last = s;
    if (!s.evaluation) {
      ++episodes;
      recent_success = 0.99 * recent_success + 0.01 * (s.success ? 1.0 : 0.0);
    }
  }
  void OnTrainStats(const training_stats_t& s) override { bus_.Publish("AGENT_TRAIN", s); }
  void OnPolicySnapshot(const policy_snapshot_t& s) override {
    bus_.Publish("AGENT_POLICY_SNAPSHOT", s);
  }
  void OnEpisodesDiscarded(int count, const std::string& reason) override {
    spdlog::warn(
        "{}: discarded the {} partial episodes of the batch (not stored, not published); "
        "running them again",
        reason, count);
    std::lock_guard<std::mutex> lock(mutex);
    discarded += count;
  }
  void OnEvaluation(const evaluation_result_t& r) override {
    PublishRecord("AGENT_EVAL", r.record, Encode(r));
    spdlog::info("evaluation after {} episodes: success {:.1f} %, return {:.2f} +- {:.2f}",
                 r.episode, 100.0 * r.success_rate, r.mean_return, r.std_return);
  }
  std::mutex mutex;
  std::condition_variable acknowledged;  // the outbox shrank
  std::unique_ptr<RecordOutbox> outbox;  // set before the first record
  std::unique_ptr<BayesResync> resync;   // with Bayes on, set before the first episode
  episode_summary_t last{};
  int64_t episodes = 0;
  int64_t discarded = 0;  // partial episodes discarded (OnEpisodesDiscarded)
  double recent_success = 0.0;

 private:
  void PublishRecord(const char* channel, int64_t record, std::vector<uint8_t> bytes) {
    // Into the outbox first: the acknowledgement may come back before PublishRaw returns.
    {
      std::lock_guard<std::mutex> lock(mutex);
      outbox->Add(record, channel, bytes, MonotonicSeconds());
    }
    bus_.PublishRaw(channel, bytes.data(), static_cast<int>(bytes.size()));
  }

  LcmBus& bus_;
};

// The agent's heartbeat and the logger's acknowledgements, on a bus and a thread of their own: a
// long update phase must not silence the beat, nor hold back the re-sending of records a logger
// lacks. Runs from construction until Stop() (or destruction).
class HeartbeatThread {
 public:
  HeartbeatThread(const std::string& url, const AgentOptions& o, LcmObserver& observer,
                  const uncertainty::BayesClient* bayes, const sim::SimClient& sim)
      : observer_(observer), bayes_(bayes), sim_(sim) {
    thread_ = std::thread([this, url, instance = o.task + " " + o.trainer.algorithm,
                           run_id = o.run_name] { Loop(url, instance, run_id); });
  }
  ~HeartbeatThread() { Stop(); }
  HeartbeatThread(const HeartbeatThread&) = delete;
  HeartbeatThread& operator=(const HeartbeatThread&) = delete;

  void SetError() { state_ = heartbeat_t::STATE_ERROR; }
  void Stop() {
    done_ = true;
    if (thread_.joinable()) thread_.join();
  }

 private:
  void Loop(const std::string& url, const std::string& instance, const std::string& run_id) {
    LcmBus bus(url);
    Heartbeat beat("bdrl-agent", instance, run_id);
    CounterSet counters;
    bus.Subscribe<record_ack_t>(
        kRecordAckChannel,
        [this, &bus, &run_id](const std::string&, const record_ack_t& ack) {
          if (ack.run_id != run_id) return;
          std::vector<RecordOutbox::Message> resend;
          {
            std::lock_guard<std::mutex> lock(observer_.mutex);
            if (!observer_.outbox) return;
            resend = observer_.outbox->OnAck(ack.timeline, ack.next_record, MonotonicSeconds());
          }
          observer_.acknowledged.notify_all();
          for (const auto& m : resend) {
            bus.PublishRaw(m.channel, m.bytes.data(), static_cast<int>(m.bytes.size()));
          }
        },
        nullptr, 1000);
    bus.Subscribe<heartbeat_t>(
        kHeartbeatChannel,
        [this, &run_id](const std::string&, const heartbeat_t& b) {
          if (b.service == "bdrl-uncertainty" && b.run_id == run_id) OnServiceBeat(b);
        },
        nullptr, 200);
    // The beat's rate: env steps per second since the last beat, by the newest episode's count.
    int64_t steps_at_beat = -1;
    double beat_at = MonotonicSeconds();
    while (!done_) {
      const double now = MonotonicSeconds();
      if (beat.Due(now)) {
        Update(&beat, &counters);
        int64_t steps = 0;
        {
          std::lock_guard<std::mutex> lock(observer_.mutex);
          steps = observer_.last.env_steps;
        }
        const double rate = steps_at_beat >= 0 && now > beat_at
                                ? static_cast<double>(steps - steps_at_beat) / (now - beat_at)
                                : 0.0;
        steps_at_beat = steps;
        beat_at = now;
        beat.Tick(bus, now, counters, std::max(rate, 0.0));
      }
      Resend(bus, now);
      bus.Handle(50);  // acknowledgements; returns at the latest after the beat cadence
    }
    Update(&beat, &counters);  // the final counts, on the last beat
    beat.SetState(heartbeat_t::STATE_STOPPED, "stopped");
    beat.Tick(bus, MonotonicSeconds(), counters, 0.0);
  }

  static int64_t BeatCounter(const heartbeat_t& b, const std::string& name) {
    for (int i = 0; i < b.num_counters; ++i) {
      if (b.counter_names[static_cast<size_t>(i)] == name) {
        return b.counter_values[static_cast<size_t>(i)];
      }
    }
    return 0;
  }

  // A beat of the run's bdrl-uncertainty: a new pid is a restarted service, which gets the
  // episodes it no longer holds re-sent.
  void OnServiceBeat(const heartbeat_t& b) {
    std::lock_guard<std::mutex> lock(observer_.mutex);
    BayesResync* r = observer_.resync.get();
    if (r == nullptr || b.pid <= 0) return;
    const int64_t held = BeatCounter(b, "episodes_held");
    // The validator lets any finite uptime through: a negative one counts as a process that
    // has just started, a huge one as one that was always there.
    const double uptime = std::isfinite(b.uptime_s) ? std::max(b.uptime_s, 0.0) : 1e300;
    if (!r->OnServiceBeat(b.pid, held, BeatCounter(b, "checkpoint_episodes"),
                          MonotonicSeconds() - uptime)) {
      return;
    }
    const std::string from =
        r->previous_pid() != 0 ? std::to_string(r->previous_pid()) : "one never heard";
    if (r->queued_count() > 0) {
      spdlog::warn(
          "bdrl-uncertainty restarted (pid {} -> {}) holding {} episodes: re-sending episodes "
          "{}..{} ({})",
          from, b.pid, held, r->queued_first(), r->queued_first() + r->queued_count() - 1,
          r->queued_count());
    } else {
      spdlog::warn("bdrl-uncertainty restarted (pid {} -> {}) holding {} episodes: none to re-send",
                   from, b.pid, held);
    }
    resending_ = r->queued_count() > 0;
  }

  void Resend(LcmBus& bus, double now) {
    std::vector<BayesResync::Episode> episodes;
    {
      std::lock_guard<std::mutex> lock(observer_.mutex);
      BayesResync* r = observer_.resync.get();
      if (r == nullptr || !resending_) return;
      episodes = r->TakeResend(now);
      if (r->queued() == 0) {
        resending_ = false;
        spdlog::info("re-sent {} episodes to bdrl-uncertainty ({} in all)", r->queued_count(),
                     r->resent());
      }
    }
    for (const auto& e : episodes) {
      bus.PublishRaw(uncertainty::kEpisodeResendChannel, e.bytes.data(),
                     static_cast<int>(e.bytes.size()));
    }
  }

  void Update(Heartbeat* beat, CounterSet* counters) {
    std::lock_guard<std::mutex> lock(observer_.mutex);
    const int64_t degraded = bayes_ ? bayes_->degraded_steps() : 0;
    const bool ok = state_ == heartbeat_t::STATE_OK;
    const bool sim_wait = ok && sim_.waiting();
    const bool warn = sim_wait || (ok && bayes_ && bayes_->degraded());
    beat->SetState(warn ? heartbeat_t::STATE_WARN : state_.load(),
                   sim_wait ? "waiting for bdrl-sim to answer again"
                   : warn
                       ? "Bayes degraded: policy actions (" + std::to_string(degraded) + " steps)"
                       : "episode " + std::to_string(observer_.episodes));
    counters->Add("bayes_degraded_steps", degraded - counters->Get("bayes_degraded_steps"));
    counters->Add("episodes", observer_.episodes - counters->Get("episodes"));
    counters->Add("sim_retransmits", sim_.retransmits() - counters->Get("sim_retransmits"));
    counters->Add("sim_outages", sim_.outages() - counters->Get("sim_outages"));
    counters->Add("discarded_episodes", observer_.discarded - counters->Get("discarded_episodes"));
    const auto set = [counters](const char* name, int64_t value) {
      counters->Add(name, value - counters->Get(name));
    };
    if (const BayesResync* r = observer_.resync.get()) {
      set("bayes_restarts", r->restarts());
      set("bayes_resent_episodes", r->resent());
      set("bayes_kept_dropped", r->dropped());
    }
    if (const RecordOutbox* o = observer_.outbox.get()) {
      set("records", o->published());
      set("records_acked", o->acknowledged());
      set("records_resent", o->resent());
      set("records_dropped", o->dropped());
      // No gauge of the records pending: heartbeat counters only rise (the launcher's
      // HeartbeatGate takes a fall for a forged or replayed beat).
    }
  }

  LcmObserver& observer_;
  const uncertainty::BayesClient* bayes_;
  const sim::SimClient& sim_;
  std::atomic<bool> done_{false};
  std::atomic<int8_t> state_{heartbeat_t::STATE_OK};
  bool resending_ = false;  // under observer_.mutex
  std::thread thread_;
};

// runs/<run>/summary.json: the run's identity and numbers (run_summary.h).
void WriteSummary(const std::filesystem::path& path, const AgentOptions& o,
                  const std::string& config_yaml, const Trainer& t,
                  const evaluation_result_t& eval) {
  RunSummary s;
  s.run_name = o.run_name;
  s.task = o.task;
  s.algorithm = o.trainer.algorithm;
  s.bayes = o.trainer.bayes;
  s.seed = o.trainer.seed;
  s.config_fnv1a64 = Fnv1a64Hex(config_yaml);
  s.git_revision = GitRevision();
  s.episodes = t.episodes_done();
  s.env_steps = t.env_steps();
  s.grasped_episodes = t.grasped_episodes();
  s.discarded_episodes = t.discarded_episodes();
  SummarizeReturns(t.returns(), t.successes(), &s);
  s.eval_episodes = eval.num_episodes;
  s.eval_success = eval.success_rate;
  s.eval_return = eval.mean_return;
  s.wall_s = t.elapsed_s();
  s.env_steps_per_s = static_cast<double>(t.env_steps()) / std::max(1e-9, t.elapsed_s());
  WriteRunSummary(path.string(), s);
}

// A progress line in the agent's log every kProgressEvery training episodes.
constexpr int64_t kProgressEvery = 100;
void LogProgress(const Trainer& t) {
  const auto& r = t.returns();
  const auto& s = t.successes();
  const size_t n = r.size(), last = std::min<size_t>(kProgressEvery, n);
  double ret = 0, success = 0;
  for (size_t i = n - last; i < n; ++i) {
    ret += r[i] / static_cast<double>(last);
    success += s[i] / static_cast<double>(last);
  }
  spdlog::info(
      "episode {}: last {} training episodes success {:.1f} %, return {:.2f}; {:.0f} env "
      "steps/s",
      t.episodes_done(), last, 100.0 * success, ret,
      static_cast<double>(t.env_steps()) / std::max(1e-9, t.elapsed_s()));
}

// The Bayesian selector's client, or null without Bayes.
std::unique_ptr<uncertainty::BayesClient> MakeBayesClient(LcmBus& bus, const AgentOptions& o) {
  if (!o.trainer.bayes) return nullptr;
  if (!sim::WaitForHeartbeat(bus, "bdrl-uncertainty", 5.0)) {
    spdlog::warn(
        "no bdrl-uncertainty heartbeat within 5 s: running degraded (policy actions) "
        "until it answers");
  }
  if (o.bayes_lockstep) {
    return std::make_unique<uncertainty::BayesClient>(bus, o.run_name, o.bayes_lockstep_timeout_ms,
                                                      100, o.bayes_timeout_ms);
  }
  return std::make_unique<uncertainty::BayesClient>(
      bus, o.run_name, o.bayes_timeout_ms, std::max(1, o.bayes_timeout_ms / 2), o.bayes_timeout_ms);
}

// Trains to o.trainer.episodes (checkpoints on the way and at the end), evaluates, writes
// summary.json unless stopped by a signal, and prints the result line.
void Train(const AgentOptions& o, const std::filesystem::path& run_dir,
           const std::string& config_yaml, const std::string& checkpoint, Trainer& trainer) {
  int64_t next_checkpoint = trainer.episodes_done() + o.checkpoint_every;
  int64_t next_progress = trainer.episodes_done() + kProgressEvery;
  while (trainer.episodes_done() < o.trainer.episodes && !StopRequested()) {
    trainer.Train(1);
    if (trainer.episodes_done() >= next_progress) {
      LogProgress(trainer);
      next_progress += kProgressEvery;
    }
    if (o.checkpoint_every > 0 && trainer.episodes_done() >= next_checkpoint) {
      trainer.SaveCheckpoint(checkpoint);
      next_checkpoint += o.checkpoint_every;
    }
  }
  trainer.SaveCheckpoint(checkpoint);
  const auto r = trainer.Evaluate(o.trainer.eval_episodes);
  if (!StopRequested()) WriteSummary(run_dir / "summary.json", o, config_yaml, trainer, r);
  std::printf(
      "%s: %lld episodes, %lld env steps; final evaluation success %.1f %% over %d "
      "episodes, return %.2f; run folder %s\n",
      o.run_name.c_str(), static_cast<long long>(trainer.episodes_done()),
      static_cast<long long>(trainer.env_steps()), 100.0 * r.success_rate, o.trainer.eval_episodes,
      r.mean_return, run_dir.c_str());
}

// Waits up to timeout_s for bdrl-logger to acknowledge every record (the heartbeat thread
// re-sends what it lacks). No wait when no logger has ever acknowledged one: the agent was
// started without one.
void DrainRecords(LcmObserver& observer, double timeout_s) {
  std::unique_lock<std::mutex> lock(observer.mutex);
  RecordOutbox& outbox = *observer.outbox;
  if (outbox.pending() == 0) return;
  if (!outbox.heard()) {
    spdlog::warn("no bdrl-logger acknowledged any record: records {} unacknowledged",
                 outbox.DescribePending());
    return;
  }
  spdlog::info("waiting up to {:.0f} s for bdrl-logger to acknowledge records {}", timeout_s,
               outbox.DescribePending());
  const double deadline = MonotonicSeconds() + timeout_s;
  while (outbox.pending() > 0 && !StopRequested() && MonotonicSeconds() < deadline) {
    // Slices, so that a stop signal ends the wait promptly.
    observer.acknowledged.wait_for(lock, std::chrono::milliseconds(100));
  }
  if (outbox.pending() > 0) {
    spdlog::error(
        "bdrl-logger did not acknowledge records {} within {:.0f} s: the run's records are short",
        outbox.DescribePending(), timeout_s);
  } else {
    spdlog::info("bdrl-logger acknowledged every record");
  }
}

// runs/<run>/records.json, after the drain.
void WriteRecords(const std::filesystem::path& run_dir, LcmObserver& observer,
                  const Trainer& trainer, int64_t first_episode) {
  std::lock_guard<std::mutex> lock(observer.mutex);
  RecordCount c;
  c.records = trainer.records();
  c.first_episode = first_episode;
  c.episodes = trainer.episodes_done();
  c.timeline = trainer.timeline();
  c.timeline_start = trainer.timeline_start();
  c.published = observer.outbox->published();
  c.acknowledged = observer.outbox->acknowledged();
  c.resent = observer.outbox->resent();
  c.unacknowledged = observer.outbox->DescribePending();
  WriteRecordCount((run_dir / "records.json").string(), c);
}

// The run's work (evaluation only, or training); returns the exit code.
int Work(const AgentOptions& o, const AgentRunOptions& run, const std::filesystem::path& run_dir,
         const std::string& config_yaml, Trainer& trainer, HeartbeatThread& beat) {
  const std::string checkpoint = (run_dir / "checkpoint.bnn").string();
  try {
    if (run.eval > 0) {
      const auto r = trainer.Evaluate(run.eval);
      std::printf("%s: %d deterministic episodes, success %.1f %%, return %.2f\n",
                  o.run_name.c_str(), run.eval, 100.0 * r.success_rate, r.mean_return);
    } else {
      Train(o, run_dir, config_yaml, checkpoint, trainer);
    }
    if (o.trainer.critic_gate != "off") {
      spdlog::info("critic gate ({}): the critic overruled {} Bayesian actions",
                   o.trainer.critic_gate, trainer.gated_steps());
    }
  } catch (const sim::SimTimeoutError& e) {
    beat.SetError();
    spdlog::error("{} (the partial episode was discarded)", e.what());
    trainer.SaveCheckpoint(checkpoint);
    return 3;
  } catch (const std::exception& e) {
    spdlog::error("bdrl-agent: {}", e.what());
    return 1;
  }
  return 0;
}

}  // namespace

int RunAgent(AgentOptions& o, const ConfigSchema& schema, const AgentRunOptions& run) {
  const sim::TaskId task = RequireTask(o.task);
  if (o.run_name.empty()) {
    o.run_name = MakeRunName(o.task, o.trainer.algorithm, o.trainer.bayes, o.trainer.seed,
                             RunStamp(std::time(nullptr)));
  }
  o.trainer.run_id = o.run_name;
  const std::filesystem::path run_dir = std::filesystem::path(o.runs_dir) / o.run_name;
  std::filesystem::create_directories(run_dir);
  const std::string config_yaml = schema.ToYaml();
  WriteFileAtomically((run_dir / "config.yaml").string(), config_yaml);

  LcmBus bus(run.url);
  if (!sim::WaitForHeartbeat(bus, "bdrl-sim", 10.0)) {
    spdlog::error("no bdrl-sim heartbeat on {} within 10 s: start bdrl-sim --task {} first",
                  bus.url(), o.task);
    return 1;
  }
  std::vector<int> ids(static_cast<size_t>(o.envs));
  std::iota(ids.begin(), ids.end(), o.env_id_offset);
  sim::SimClientOptions sim_options;
  sim_options.attempt_timeout_ms = o.sim_timeout_ms;
  sim_options.max_attempts = o.sim_attempts;
  sim_options.outage_wait_s = run.sim_outage_s;
  LcmVectorEnv lcm_env(bus, o.run_name, task, ids, sim_options);
  DenseRewardEnv dense(lcm_env);
  VectorEnv& env = o.reward_type == "dense" ? static_cast<VectorEnv&>(dense) : lcm_env;
  const VectorEnvSpec& spec = env.spec();
  AlgorithmPair algo = MakeAlgorithm(o, spec.obs_dim + spec.goal_dim, spec.action_dim);
  LcmObserver observer(bus);
  Trainer trainer(o.trainer, env, std::move(algo.off_policy), std::move(algo.on_policy), &observer);
  const std::unique_ptr<uncertainty::BayesClient> bayes = MakeBayesClient(bus, o);
  if (bayes) trainer.set_action_selector(bayes.get());
  int64_t first_episode = 0;  // the first training episode this run folder holds
  if (!run.resume.empty()) {
    trainer.LoadCheckpoint(run.resume + "/checkpoint.bnn");
    spdlog::info("resumed {} at episode {}, record {}", run.resume, trainer.episodes_done(),
                 trainer.records());
    std::error_code ec;
    // Another folder (an evaluation of a finished run) holds records of its own, from 0; so
    // does a checkpoint from before records were numbered (timeline 0), whose run's CSVs the
    // logger moves aside (logger/csv_writer.h).
    if (!std::filesystem::equivalent(run.resume, run_dir, ec) || trainer.timeline() == 0) {
      trainer.RestartRecords();
      first_episode = trainer.episodes_done();
    }
  }
  // Larger than every earlier timeline of the run even if the clock went back.
  trainer.BeginTimeline(std::max(WallMicros(), trainer.timeline() + 1));
  observer.outbox = std::make_unique<RecordOutbox>(trainer.timeline());
  if (bayes) observer.resync = std::make_unique<BayesResync>();
  HeartbeatThread beat(run.url, o, observer, bayes.get(), lcm_env.client());
  const int rc = Work(o, run, run_dir, config_yaml, trainer, beat);
  if (!StopRequested()) {
    DrainRecords(observer, run.record_drain_s);
    WriteRecords(run_dir, observer, trainer, first_episode);
  }
  beat.Stop();
  return rc;
}

}  // namespace bdrl::agent
