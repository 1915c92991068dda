// bdrl-bench-sim: physics and env throughput of the four tasks.
//   BM_MjStep/<task>     raw mj_step rate of the task model (items = mj_step calls)
//   BM_EnvStep/<task>    in-process env steps (20 substeps + observation; items = env steps)
//   BM_LcmEnvStep/<task>/<envs> env steps through a bdrl-sim child process over LCM, 4 or
//                        16 envs in lockstep (items = env steps). Needs a multicast route: run it
//                        through scripts/bench.sh, which uses a private network namespace.
// Targets (issue 2): EnvStep >= 0.8 x MjStep / 20; LcmEnvStep >= 0.9 x EnvStep.
#include <benchmark/benchmark.h>
#include <mujoco/mujoco.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "common/lcm_bus.h"
#include "sim_service/fetch_env.h"
#include "sim_service/sim_client.h"

namespace {

using bdrl::sim::FetchEnv;
using bdrl::sim::TaskId;

constexpr TaskId kTasks[] = {TaskId::kReach, TaskId::kPush, TaskId::kPickAndPlace, TaskId::kSlide};

TaskId TaskOf(const benchmark::State& state) { return kTasks[state.range(0)]; }

// Random actions drawn once, so the timed loop does no sampling.
std::vector<double> ActionTable(int rows) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> table(static_cast<size_t>(rows * bdrl::sim::kActionDim));
  for (auto& a : table) a = u(rng);
  return table;
}

void BM_MjStep(benchmark::State& state) {
  FetchEnv env(TaskOf(state));
  env.Reset(1);
  const double zero[4] = {0, 0, 0, 0};
  env.Step(zero);  // anchors the mocap on the gripper, as in a real episode
  const mjModel* m = env.model();
  mjData* d = mj_makeData(m);
  mj_copyData(d, m, env.data());
  int64_t n = 0;
  for (auto _ : state) {
    mj_step(m, d);
    if (++n % 1000 == 0) mj_copyData(d, m, env.data());  // stay near the task's state
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(bdrl::sim::GetTaskParams(TaskOf(state)).name);
  mj_deleteData(d);
}

void BM_EnvStep(benchmark::State& state) {
  FetchEnv env(TaskOf(state));
  const std::vector<double> actions = ActionTable(bdrl::sim::kMaxEpisodeSteps);
  uint64_t seed = 1;
  env.Reset(seed);
  for (auto _ : state) {
    if (env.elapsed_steps() == bdrl::sim::kMaxEpisodeSteps) env.Reset(++seed);
    benchmark::DoNotOptimize(
        env.Step(&actions[static_cast<size_t>(env.elapsed_steps() * bdrl::sim::kActionDim)]));
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(bdrl::sim::GetTaskParams(TaskOf(state)).name);
}

void BM_LcmEnvStep(benchmark::State& state) {
  const int kEnvs = static_cast<int>(state.range(1));
  const std::string task = bdrl::sim::GetTaskParams(TaskOf(state)).name;
  const std::string sim = BDRL_BINARY_DIR "/sim_service/bdrl-sim";
  const std::string envs = std::to_string(kEnvs);
  const pid_t pid = fork();
  if (pid == 0) {
    execl(sim.c_str(), sim.c_str(), "--task", task.c_str(), "--envs", envs.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  try {
    bdrl::LcmBus bus;
    if (!bdrl::sim::WaitForHeartbeat(bus, "bdrl-sim", 20.0)) {
      state.SkipWithError("bdrl-sim did not start");
    } else {
      std::vector<int> ids(static_cast<size_t>(kEnvs));
      for (int i = 0; i < kEnvs; ++i) ids[static_cast<size_t>(i)] = i;
      bdrl::sim::SimClient client(bus, "bench-" + task, ids);
      const std::vector<double> table = ActionTable(bdrl::sim::kMaxEpisodeSteps * kEnvs);
      int64_t episode = 0;
      int t = bdrl::sim::kMaxEpisodeSteps;
      for (auto _ : state) {
        if (t == bdrl::sim::kMaxEpisodeSteps) {
          std::vector<int64_t> seeds(static_cast<size_t>(kEnvs));
          for (int i = 0; i < kEnvs; ++i) seeds[static_cast<size_t>(i)] = kEnvs * episode + i;
          client.Reset(seeds);
          ++episode;
          t = 0;
        }
        client.Step(&table[static_cast<size_t>(t * kEnvs * bdrl::sim::kActionDim)]);
        ++t;
      }
      state.SetItemsProcessed(state.iterations() * kEnvs);
      state.counters["retransmits"] = static_cast<double>(client.retransmits());
    }
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
  }
  kill(pid, SIGTERM);
  waitpid(pid, nullptr, 0);
  state.SetLabel(task + " (" + std::to_string(kEnvs) + " envs, 1 bdrl-sim)");
}

BENCHMARK(BM_MjStep)->DenseRange(0, 3)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_EnvStep)->DenseRange(0, 3)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_LcmEnvStep)
    ->ArgsProduct({{0, 1, 2, 3}, {4, 16}})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime()
    ->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
