// bdrl-bench-uncertainty: reply latency of bdrl-uncertainty over LCM.
//   BM_UncertaintyReply/0  a bdrl-uncertainty child process with the default network
//                          (2 x 256 trunk, T = 20), 2 envs of FetchPush (state_dim 28) per
//                          request, no training (items = replies)
//   BM_UncertaintyReply/1  the same, warm, training without pause between requests: a reply
//                          may wait for one update (the worst case of the service loop)
//   BM_UncertaintyReply/<case>/1  as bdrl-launch places a Bayes run: this process (the agent)
//                          and the service's serving thread on the last allowed CPU, the
//                          training thread on the others (/0: nothing pinned)
//   BM_UncertaintyCheckpoint/3000/<load>  saving (0) or loading (1) a checkpoint with the
//                          replay of a 3000-episode FetchPush run, in process
// Counters p50_us / p99_us: round-trip latency. Target: p99 <= 2 ms for case 0.
// Needs a multicast route: run it through scripts/bench.sh (a private network namespace).
#include <benchmark/benchmark.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "bdrl/episode_data_t.hpp"
#include "bdrl/heartbeat_t.hpp"
#include "bdrl/uncertainty_reply_t.hpp"
#include "bdrl/uncertainty_request_t.hpp"
#include "common/clock.h"
#include "common/cpu_list.h"
#include "common/heartbeat.h"
#include "common/lcm_bus.h"
#include "uncertainty_service/uncertainty_server.h"

namespace {

constexpr int kEnvs = 2, kState = 28, kObs = 25, kAct = 4, kSteps = 50;

bdrl::uncertainty_request_t Request(int64_t seq) {
  bdrl::uncertainty_request_t r{};
  r.run_id = "bench";
  r.seq = seq;
  r.episode = 100;
  r.num_envs = kEnvs;
  r.state_dim = kState;
  r.action_dim = kAct;
  for (int e = 0; e < kEnvs; ++e) {
    std::vector<float> s(kState), a(kAct);
    for (int j = 0; j < kState; ++j) s[static_cast<size_t>(j)] = std::sin(0.1f * (seq + j + e));
    for (int j = 0; j < kAct; ++j) a[static_cast<size_t>(j)] = 0.3f * std::cos(0.2f * (seq + j));
    r.state.push_back(s);
    r.prev_action.push_back(a);
    r.policy_action.push_back(a);
  }
  return r;
}

bdrl::episode_data_t Episode(int64_t index) {
  bdrl::episode_data_t d{};
  d.run_id = "bench";
  d.episode = index;
  d.num_steps = kSteps;
  d.obs_dim = kObs;
  d.num_states = kSteps + 1;
  d.action_dim = kAct;
  for (int t = 0; t <= kSteps; ++t) {
    std::vector<float> o(kObs);
    for (int j = 0; j < kObs; ++j)
      o[static_cast<size_t>(j)] = std::sin(0.05f * t * (j + 1) + index);
    d.observation.push_back(o);
    d.achieved_goal.emplace_back(o.begin(), o.begin() + 3);
  }
  for (int t = 0; t < kSteps; ++t) d.action.emplace_back(kAct, std::cos(0.1f * t));
  d.reward.assign(kSteps, -1.0f);
  d.source.assign(kSteps, 0);
  d.u_model.assign(kSteps, 0.0f);
  d.u_aleatoric = d.u_model;
  d.u_reward = d.u_model;
  return d;
}

void BM_UncertaintyReply(benchmark::State& state) {
  const bool training = state.range(0) == 1;
  const std::vector<int> allowed = bdrl::AllowedCpus();
  const bool pinned = state.range(1) == 1 && allowed.size() >= 2;
  const std::string service = BDRL_BINARY_DIR "/uncertainty_service/bdrl-uncertainty";
  std::vector<std::string> argv = {service,     "--task",
                                   "FetchPush", "--run-id",
                                   "bench",     "--warmup-episodes",
                                   "1",         "--warmup-updates",
                                   "1",         "--updates-per-episode",
                                   "0"};
  if (pinned) {
    argv.insert(argv.end(), {"--serve-cpus", std::to_string(allowed.back()), "--train-cpus",
                             bdrl::FormatCpuList({allowed.begin(), allowed.end() - 1})});
  }
  std::vector<char*> args;  // built before fork: the child only execs
  for (auto& a : argv) args.push_back(a.data());
  args.push_back(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    execv(args[0], args.data());
    _exit(127);
  }
  if (pinned) bdrl::PinThisThread({allowed.back()});
  try {
    bdrl::LcmBus bus;
    bool alive = false;
    int64_t want = -1, got = -1;
    bus.Subscribe<bdrl::heartbeat_t>(bdrl::kHeartbeatChannel,
                                     [&](const std::string&, const bdrl::heartbeat_t& b) {
                                       if (b.service == "bdrl-uncertainty") alive = true;
                                     });
    bus.Subscribe<bdrl::uncertainty_reply_t>(
        "BAYES_UNCERTAINTY", [&](const std::string&, const bdrl::uncertainty_reply_t& r) {
          if (r.seq == want) got = r.seq;
        });
    const double deadline = bdrl::MonotonicSeconds() + 20.0;
    while (!alive && bdrl::MonotonicSeconds() < deadline) bus.Handle(50);
    if (!alive) throw std::runtime_error("bdrl-uncertainty did not start");
    if (training) {
      for (int i = 0; i < 2; ++i) bus.Publish("AGENT_EPISODE_DATA", Episode(i));
    }
    std::vector<bdrl::uncertainty_request_t> requests;
    for (int i = 0; i < 64; ++i) requests.push_back(Request(i));
    std::vector<double> latency_us;
    int64_t seq = 0;
    for (auto _ : state) {
      bdrl::uncertainty_request_t& r = requests[static_cast<size_t>(seq % 64)];
      r.seq = want = ++seq;
      const auto start = std::chrono::steady_clock::now();
      bus.Publish("BAYES_REQUEST", r);
      while (got != want) {
        bus.Handle(100);
        if (std::chrono::steady_clock::now() - start > std::chrono::seconds(1)) {
          throw std::runtime_error("no reply within 1 s");
        }
      }
      latency_us.push_back(
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start)
              .count());
    }
    std::sort(latency_us.begin(), latency_us.end());
    auto pct = [&](double q) {
      return latency_us[std::min(latency_us.size() - 1,
                                 static_cast<size_t>(q * static_cast<double>(latency_us.size())))];
    };
    state.SetItemsProcessed(state.iterations());
    state.counters["p50_us"] = pct(0.50);
    state.counters["p99_us"] = pct(0.99);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
  }
  kill(pid, SIGTERM);
  waitpid(pid, nullptr, 0);
  if (pinned) bdrl::PinThisThread(allowed);
  state.SetLabel(
      std::string(training ? "2 envs, T=20, training between requests" : "2 envs, T=20, idle") +
      (pinned ? ", served on the caller's CPU" : ", unpinned"));
}

// The same request answered in process (no LCM): the compute part of the round trip.
void BM_UncertaintyAnswer(benchmark::State& state) {
  bdrl::uncertainty::UncertaintyServerConfig config;
  config.run_id = "bench";
  config.network.state_dim = kState;
  config.warmup_episodes = 1;
  config.warmup_updates = 1;
  bdrl::uncertainty::UncertaintyServer server(config);
  std::string error;
  for (int i = 0; i < 2; ++i) {
    if (!server.AddEpisode(Episode(i), &error)) {
      state.SkipWithError(error.c_str());
      return;
    }
  }
  server.Train();
  std::vector<bdrl::uncertainty_request_t> requests;
  for (int i = 0; i < 64; ++i) requests.push_back(Request(i));
  int64_t seq = 0;
  for (auto _ : state) {
    bdrl::uncertainty_request_t& r = requests[static_cast<size_t>(seq % 64)];
    r.seq = ++seq;
    const bdrl::uncertainty_reply_t* reply = nullptr;
    server.HandleRequest(r, &reply);
    benchmark::DoNotOptimize(reply);
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel("2 envs, T=20, in process");
}
BENCHMARK(BM_UncertaintyAnswer)->Unit(benchmark::kMicrosecond);

// A checkpoint of a service that has seen <arg> FetchPush episodes (3000: a whole grid run),
// replay included, saved (/0) or loaded (/1) through the file system: the pause of the training
// thread at each checkpoint_every, and of a restarted service before it answers.
void BM_UncertaintyCheckpoint(benchmark::State& state) {
  const int episodes = static_cast<int>(state.range(0));
  const bool load = state.range(1) != 0;
  bdrl::uncertainty::UncertaintyServerConfig config;
  config.run_id = "bench";
  config.network.state_dim = kState;
  bdrl::uncertainty::UncertaintyServer server(config), loaded(config);
  std::string error;
  for (int i = 0; i < episodes; ++i) {
    if (!server.AddEpisode(Episode(i), &error)) {
      state.SkipWithError(error.c_str());
      return;
    }
  }
  server.Train();
  const std::string path = "/tmp/bdrl-bench-uncertainty-checkpoint.bnn";
  server.SaveCheckpoint(path);
  for (auto _ : state) {
    if (load) {
      loaded.LoadCheckpoint(path);
    } else {
      server.SaveCheckpoint(path);
    }
  }
  state.counters["file_MB"] = static_cast<double>(std::filesystem::file_size(path)) / 1e6;
  std::filesystem::remove(path);
  state.SetLabel(std::to_string(episodes) + " FetchPush episodes, " + (load ? "load" : "save"));
}
BENCHMARK(BM_UncertaintyCheckpoint)
    ->ArgsProduct({{3000}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK(BM_UncertaintyReply)
    ->ArgsProduct({{0, 1}, {0, 1}})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime()
    ->MinTime(3.0);

}  // namespace

BENCHMARK_MAIN();
