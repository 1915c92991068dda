// bdrl-bench-sim: physics and env throughput of the four tasks.
//   BM_MjStep/<task>     raw mj_step rate of the task model (items = mj_step calls)
//   BM_EnvStep/<task>    in-process env steps (20 substeps + observation; items = env steps)
//   BM_EnvStepLockstep/<task>/<envs> in-process, 4 or 16 envs stepped in turn, as one bdrl-sim
//                        steps the envs it serves (items = env steps): the same work as
//                        BM_LcmEnvStep without LCM, so the two differ only by the transport.
//   BM_LcmEnvStep/<task>/<envs>/<batch>/<pinned> env steps through a bdrl-sim child process
//                        over LCM, 4 or 16 envs in lockstep (items = env steps); batch 1 sends
//                        each step as one SIM_COMMAND_BATCH (SimClient's default), batch 0 as
//                        one SIM_COMMAND per env (the protocol before batches, for comparison);
//                        pinned 1 runs client and sim on one CPU, as bdrl-launch places an agent
//                        and its sim (launcher/cpu_placement.h), pinned 0 lets the scheduler
//                        place them (each round then pays a cross-core wake-up). Needs a multicast
//                        route: run it through scripts/bench.sh, which uses a private network
//                        namespace. Counter steps_per_cpu_s: env steps per CPU second of the
//                        client and bdrl-sim together, which, unlike the wall-clock rate, hardly
//                        depends on how many other processes share the cores.
// Targets: EnvStep >= 0.8 x MjStep / 20; LcmEnvStep >= 0.9 x EnvStep.
#include <benchmark/benchmark.h>
#include <mujoco/mujoco.h>
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <fstream>
#include <memory>
#include <random>
#include <sstream>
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

// CPU seconds (user + system) used so far by process `pid`, from /proc/<pid>/stat.
double ProcessCpuSeconds(pid_t pid) {
  std::ifstream file("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  std::getline(file, line);
  const size_t name_end = line.rfind(')');  // the command name may hold spaces
  if (name_end == std::string::npos) return 0.0;
  std::istringstream fields(line.substr(name_end + 1));
  std::string skipped;
  for (int field = 3; field < 14; ++field) fields >> skipped;  // state .. cmajflt
  long user_ticks = 0, system_ticks = 0;
  fields >> user_ticks >> system_ticks;  // fields 14 and 15
  return static_cast<double>(user_ticks + system_ticks) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

double OwnCpuSeconds() {
  timespec now{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &now);
  return static_cast<double>(now.tv_sec) + 1e-9 * static_cast<double>(now.tv_nsec);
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

void BM_EnvStepLockstep(benchmark::State& state) {
  const int n = static_cast<int>(state.range(1));
  std::vector<std::unique_ptr<FetchEnv>> envs;
  for (int i = 0; i < n; ++i) envs.push_back(std::make_unique<FetchEnv>(TaskOf(state)));
  const std::vector<double> table = ActionTable(bdrl::sim::kMaxEpisodeSteps * n);
  int64_t episode = 0;
  int t = bdrl::sim::kMaxEpisodeSteps;
  for (auto _ : state) {
    if (t == bdrl::sim::kMaxEpisodeSteps) {
      for (int i = 0; i < n; ++i) envs[static_cast<size_t>(i)]->Reset(n * episode + i);
      ++episode;
      t = 0;
    }
    for (int i = 0; i < n; ++i) {
      benchmark::DoNotOptimize(envs[static_cast<size_t>(i)]->Step(
          &table[static_cast<size_t>((t * n + i) * bdrl::sim::kActionDim)]));
    }
    ++t;
  }
  state.SetItemsProcessed(state.iterations() * n);
  state.SetLabel(std::string(bdrl::sim::GetTaskParams(TaskOf(state)).name) + " (" +
                 std::to_string(n) + " envs in turn)");
}

// Pins this process (and the children it forks afterwards) to its last allowed CPU for its
// lifetime; restores the affinity it had when destroyed.
class PinToOneCpu {
 public:
  explicit PinToOneCpu(bool pin) {
    CPU_ZERO(&saved_);
    if (!pin || sched_getaffinity(0, sizeof(saved_), &saved_) != 0) return;
    int last = -1;
    for (int c = 0; c < CPU_SETSIZE; ++c) {
      if (CPU_ISSET(c, &saved_)) last = c;
    }
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(last, &one);
    pinned_ = sched_setaffinity(0, sizeof(one), &one) == 0;
    cpu_ = last;
  }
  ~PinToOneCpu() {
    if (pinned_) sched_setaffinity(0, sizeof(saved_), &saved_);
  }
  PinToOneCpu(const PinToOneCpu&) = delete;
  PinToOneCpu& operator=(const PinToOneCpu&) = delete;
  bool pinned() const { return pinned_; }
  int cpu() const { return cpu_; }

 private:
  cpu_set_t saved_;
  bool pinned_ = false;
  int cpu_ = -1;
};

void BM_LcmEnvStep(benchmark::State& state) {
  const int kEnvs = static_cast<int>(state.range(1));
  const bool batch = state.range(2) != 0;
  const PinToOneCpu pin(state.range(3) != 0);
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
      bdrl::sim::SimClientOptions options;
      options.batch = batch;
      bdrl::sim::SimClient client(bus, "bench-" + task, ids, options);
      const std::vector<double> table = ActionTable(bdrl::sim::kMaxEpisodeSteps * kEnvs);
      int64_t episode = 0;
      int t = bdrl::sim::kMaxEpisodeSteps;
      const double cpu_start = OwnCpuSeconds() + ProcessCpuSeconds(pid);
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
      const double cpu = OwnCpuSeconds() + ProcessCpuSeconds(pid) - cpu_start;
      state.SetItemsProcessed(state.iterations() * kEnvs);
      state.counters["retransmits"] = static_cast<double>(client.retransmits());
      state.counters["late_replies"] = static_cast<double>(client.ignored_replies());
      state.counters["steps_per_cpu_s"] =
          static_cast<double>(state.iterations() * kEnvs) / std::max(cpu, 1e-9);
    }
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
  }
  kill(pid, SIGTERM);
  waitpid(pid, nullptr, 0);
  state.SetLabel(task + " (" + std::to_string(kEnvs) + " envs, 1 bdrl-sim, " +
                 (batch ? "batched" : "one message per env") + ", " +
                 (pin.pinned() ? "pinned to CPU " + std::to_string(pin.cpu()) : "unpinned") + ")");
}

BENCHMARK(BM_MjStep)->DenseRange(0, 3)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_EnvStep)->DenseRange(0, 3)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_EnvStepLockstep)->ArgsProduct({{0, 1, 2, 3}, {4, 16}})->Unit(benchmark::kMicrosecond);
// {task, envs, batch, pinned}: batched pinned (bdrl-launch's placement), batched unpinned, and
// one message per env pinned.
void LcmEnvStepArgs(benchmark::internal::Benchmark* b) {
  for (int task = 0; task < 4; ++task) {
    for (int envs : {4, 16}) {
      b->Args({task, envs, 1, 1});
      b->Args({task, envs, 1, 0});
      b->Args({task, envs, 0, 1});
    }
  }
}

BENCHMARK(BM_LcmEnvStep)
    ->Apply(LcmEnvStepArgs)
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime()
    ->MinTime(1.0);

}  // namespace

BENCHMARK_MAIN();
