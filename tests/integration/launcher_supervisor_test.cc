// The launcher's process supervision and run plan, with real short-lived processes and no LCM:
// a dying service is restarted within its budget and then given up on; the agent is never
// restarted; StopAll goes in reverse start order and SIGKILLs a service that ignores SIGTERM; a
// stopped service is continued so that it handles SIGTERM;
// every service of a plan gets the same run id and run folder; the agent and its sim share one
// pinned CPU and a child really runs with the CPU affinity its spec names.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "common/message_tag.h"
#include "launcher/cpu_placement.h"
#include "launcher/run_plan.h"
#include "launcher/supervisor.h"

namespace bdrl::launcher {
namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

ServiceSpec Shell(const std::string& name, const std::string& script) {
  ServiceSpec s;
  s.name = name;
  s.argv = {"/bin/sh", "-c", script};
  s.restart_delay_s = 0.0;
  s.stop_timeout_s = 5.0;
  return s;
}

// Polls until `done` or the timeout; returns every event seen.
template <typename Done>
std::vector<SupervisorEvent> PollUntil(Supervisor& sup, Done done, double timeout_s = 20.0) {
  std::vector<SupervisorEvent> all;
  const double deadline = Now() + timeout_s;
  while (!done() && Now() < deadline) {
    for (const auto& e : sup.Poll(Now())) all.push_back(e);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));  // poll interval
  }
  return all;
}

TEST(LauncherSupervisor, RestartBudgetIsBoundedThenGivesUp) {
  Supervisor sup;
  ServiceSpec spec = Shell("crasher", "exit 3");
  spec.max_restarts = 2;
  const size_t i = sup.Add(spec);
  sup.Start(i);
  bool gave_up = false;
  int exits = 0, restarts = 0;
  const double deadline = Now() + 20.0;
  while (!gave_up && Now() < deadline) {
    for (const auto& e : sup.Poll(Now())) {
      if (e.kind == SupervisorEvent::Kind::kExited) {
        ++exits;
        EXPECT_TRUE(e.will_restart);
        EXPECT_TRUE(WIFEXITED(e.status) && WEXITSTATUS(e.status) == 3);
      }
      if (e.kind == SupervisorEvent::Kind::kRestarted) ++restarts;
      if (e.kind == SupervisorEvent::Kind::kGaveUp) gave_up = true;
    }
  }
  ASSERT_TRUE(gave_up);
  EXPECT_EQ(exits, 2);
  EXPECT_EQ(restarts, 2);
  EXPECT_EQ(sup.starts(i), 3);
  EXPECT_EQ(sup.restarts(i), 2);
  EXPECT_FALSE(sup.running(i));
  // Nothing more happens after giving up.
  EXPECT_TRUE(sup.Poll(Now() + 100.0).empty());
}

TEST(LauncherSupervisor, RestartedServiceGetsANewPidAfterItsDelay) {
  Supervisor sup;
  ServiceSpec spec = Shell("sleeper", "exec sleep 30");
  spec.restart_delay_s = 0.2;
  const size_t i = sup.Add(spec);
  sup.Start(i);
  const pid_t first = sup.pid(i);
  kill(first, SIGKILL);
  const double killed = Now();
  auto events = PollUntil(sup, [&] { return sup.running(i) && sup.pid(i) != first; });
  ASSERT_TRUE(sup.running(i));
  EXPECT_NE(sup.pid(i), first);
  EXPECT_GE(Now() - killed, 0.2);
  ASSERT_GE(events.size(), 2u);
  EXPECT_EQ(events[0].kind, SupervisorEvent::Kind::kExited);
  EXPECT_TRUE(WIFSIGNALED(events[0].status));
  EXPECT_EQ(events.back().kind, SupervisorEvent::Kind::kRestarted);
  EXPECT_EQ(DescribeStatus(events[0].status).rfind("signal 9", 0), 0u);
}

// A service that stays alive but stops beating is killed as hung and restarted; one that keeps
// reporting itself alive is left alone. Poll and MarkAlive run on a clock of the test's own,
// 50 ms a round, so "beating" beats every 50 ms of that clock however late the test thread runs.
TEST(LauncherSupervisor, HungServiceIsKilledAndRestartedOnlyWithoutHeartbeats) {
  Supervisor sup;
  ServiceSpec hung = Shell("hung", "exec sleep 30");
  hung.hang_timeout_s = 0.3;
  ServiceSpec beating = Shell("beating", "exec sleep 30");
  beating.hang_timeout_s = 0.3;
  const size_t h = sup.Add(hung), b = sup.Add(beating);
  sup.Start(h);
  sup.Start(b);
  const pid_t first = sup.pid(h), steady = sup.pid(b);
  std::vector<SupervisorEvent> events;
  for (double clock = 0.0; clock < 1.5; clock += 0.05) {
    sup.MarkAlive(sup.pid(b), clock);  // the heartbeat of "beating" only
    for (const auto& e : sup.Poll(clock)) events.push_back(e);
  }
  ASSERT_GE(events.size(), 3u);
  EXPECT_EQ(events[0].kind, SupervisorEvent::Kind::kHung);
  EXPECT_EQ(events[0].index, h);
  EXPECT_EQ(events[1].kind, SupervisorEvent::Kind::kExited);
  EXPECT_TRUE(WIFSIGNALED(events[1].status) && WTERMSIG(events[1].status) == SIGKILL);
  EXPECT_TRUE(events[1].will_restart);
  EXPECT_EQ(events[2].kind, SupervisorEvent::Kind::kRestarted);
  for (const auto& e : events) EXPECT_EQ(e.index, h) << "the beating service was touched";
  EXPECT_TRUE(sup.running(b));
  EXPECT_EQ(sup.pid(b), steady);
  EXPECT_GE(sup.restarts(h), 1);
  EXPECT_NE(sup.pid(h), first);
  EXPECT_FALSE(sup.MarkAlive(first, Now())) << "the killed pid is no longer a child";
  sup.StopAll();
}

TEST(LauncherSupervisor, AgentIsReportedNotRestarted) {
  Supervisor sup;
  ServiceSpec spec = Shell("agent", "exit 0");
  spec.restart = false;
  const size_t i = sup.Add(spec);
  sup.Start(i);
  auto events = PollUntil(sup, [&] { return !sup.running(i); });
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].kind, SupervisorEvent::Kind::kExited);
  EXPECT_FALSE(events[0].will_restart);
  EXPECT_TRUE(PollUntil(
                  sup, [] { return false; }, 0.3)
                  .empty());
  EXPECT_EQ(sup.starts(i), 1);
}

TEST(LauncherSupervisor, StopAllInReverseStartOrderAndKillsAStubbornService) {
  const std::string order_file = ::testing::TempDir() + "/launcher_stop_order.txt";
  std::remove(order_file.c_str());
  Supervisor sup;
  // Each shell writes a ready file once its trap is set; the test waits for all four.
  const std::string ready = ::testing::TempDir() + "/launcher_ready_";
  for (const char* name : {"logger", "sim", "render", "agent"}) {
    std::remove((ready + name).c_str());
  }
  for (const char* name : {"logger", "sim", "render"}) {
    sup.Add(Shell(name, std::string("trap 'echo ") + name + " >> " + order_file +
                            "; exit 0' TERM; : > " + ready + name +
                            "; while :; do sleep 0.05; done"));
  }
  ServiceSpec stubborn =
      Shell("agent", "trap '' TERM; : > " + ready + "agent; while :; do sleep 0.05; done");
  stubborn.stop_timeout_s = 0.5;
  const size_t agent = sup.Add(stubborn);
  for (size_t i = 0; i < sup.size(); ++i) sup.Start(i);
  const auto all_ready = [&] {
    for (const char* name : {"logger", "sim", "render", "agent"}) {
      if (!std::ifstream(ready + name)) return false;
    }
    return true;
  };
  PollUntil(sup, all_ready);
  ASSERT_TRUE(all_ready()) << "the shells did not set their traps";
  const std::vector<pid_t> pids{sup.pid(0), sup.pid(1), sup.pid(2), sup.pid(agent)};
  const double t0 = Now();
  const auto order = sup.StopAll();
  EXPECT_GE(Now() - t0, 0.5);  // waited for the stubborn one, then SIGKILL
  EXPECT_EQ(order, (std::vector<std::string>{"agent", "render", "sim", "logger"}));
  std::ifstream in(order_file);
  std::stringstream written;
  written << in.rdbuf();
  EXPECT_EQ(written.str(), "render\nsim\nlogger\n");
  EXPECT_TRUE(WIFSIGNALED(sup.last_status(agent)));
  for (pid_t p : pids) EXPECT_NE(kill(p, 0), 0) << "pid " << p << " still there";
  for (size_t i = 0; i < sup.size(); ++i) EXPECT_FALSE(sup.running(i));
  EXPECT_TRUE(sup.Poll(Now() + 100.0).empty());  // stopped services are not restarted
}

// A stopped service (SIGSTOP: a debugger, a fault test) acts on SIGTERM only once it runs again:
// Stop continues it, so it exits through its own handler instead of waiting out the timeout for
// SIGKILL.
TEST(LauncherSupervisor, StopEndsAStoppedServiceThroughItsHandler) {
  const std::string ready = ::testing::TempDir() + "/launcher_stopped_ready";
  std::remove(ready.c_str());
  Supervisor sup;
  ServiceSpec spec =
      Shell("logger", "trap 'exit 0' TERM; : > " + ready + "; while :; do sleep 0.05; done");
  spec.stop_timeout_s = 5.0;
  const size_t i = sup.Add(spec);
  sup.Start(i);
  PollUntil(sup, [&] { return static_cast<bool>(std::ifstream(ready)); });
  ASSERT_TRUE(std::ifstream(ready)) << "the shell did not set its trap";
  ASSERT_EQ(kill(-sup.pid(i), SIGSTOP), 0);
  const double t0 = Now();
  const int status = sup.Stop(i);
  EXPECT_LT(Now() - t0, 4.0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << DescribeStatus(status);
}

TEST(LauncherSupervisor, FailedExecShowsAsExit127) {
  Supervisor sup;
  ServiceSpec spec;
  spec.name = "missing";
  spec.argv = {"/nonexistent/bdrl-nothing"};
  spec.restart = false;
  const size_t i = sup.Add(spec);
  sup.Start(i);
  auto events = PollUntil(sup, [&] { return !sup.running(i); });
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(DescribeStatus(events[0].status), "exit 127");
}

// Over several hangs of one service: each hang kills it exactly once (one kHung, then one
// exit by SIGKILL of that pid) and restarts it with a new pid, in that order every time.
TEST(LauncherSupervisor, RunCaptureHandsOverEachLineAsItIsRead) {
  std::string out;
  std::vector<std::string> lines;
  // The second line arrives in two writes a moment apart; the last has no newline.
  const int status = launcher::RunCapture(
      {"/bin/sh", "-c", "echo first; printf 'sec'; sleep 0.2; echo ond; printf tail"}, &out,
      [&](const std::string& line) { lines.push_back(line); });
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_EQ(out, "first\nsecond\ntail");
  EXPECT_EQ(lines, (std::vector<std::string>{"first", "second"}));
}

TEST(LauncherSupervisor, EachHangKillsTheServiceExactlyOnce) {
  Supervisor sup;
  ServiceSpec hung = Shell("hung", "exec sleep 30");
  hung.hang_timeout_s = 0.2;
  hung.max_restarts = 3;
  const size_t h = sup.Add(hung);
  sup.Start(h);
  std::vector<pid_t> pids{sup.pid(h)};
  bool gave_up = false;
  std::vector<SupervisorEvent> events;
  const double deadline = Now() + 30.0;
  while (!gave_up && Now() < deadline) {
    for (const auto& e : sup.Poll(Now())) {
      events.push_back(e);
      if (e.kind == SupervisorEvent::Kind::kRestarted) pids.push_back(sup.pid(h));
      gave_up |= e.kind == SupervisorEvent::Kind::kGaveUp;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));  // poll interval
  }
  ASSERT_TRUE(gave_up);
  // Three hangs restarted, the fourth given up on: Hung, Exited, Restarted three times, then
  // Hung, GaveUp.
  using K = SupervisorEvent::Kind;
  const std::vector<K> want{K::kHung,      K::kExited,    K::kRestarted, K::kHung,
                            K::kExited,    K::kRestarted, K::kHung,      K::kExited,
                            K::kRestarted, K::kHung,      K::kGaveUp};
  ASSERT_EQ(events.size(), want.size());
  for (size_t k = 0; k < want.size(); ++k) {
    EXPECT_EQ(events[k].kind, want[k]) << "event " << k;
    EXPECT_EQ(events[k].index, h);
    if (events[k].kind == K::kExited || events[k].kind == K::kGaveUp) {
      EXPECT_TRUE(WIFSIGNALED(events[k].status) && WTERMSIG(events[k].status) == SIGKILL)
          << "event " << k;
    }
  }
  ASSERT_EQ(pids.size(), 4u);
  for (size_t a = 0; a < pids.size(); ++a) {
    for (size_t b = a + 1; b < pids.size(); ++b) EXPECT_NE(pids[a], pids[b]);
  }
  EXPECT_EQ(sup.starts(h), 4);
  EXPECT_EQ(sup.restarts(h), 3);
  EXPECT_TRUE(sup.Poll(Now() + 100.0).empty());
}

// bdrl-launch's --max-restarts, --restart-delay and --hang-timeout reach every restarted
// service of the plan; a service without a heartbeat is never killed as hung, and the agent
// and the dashboard are never restarted.
TEST(LauncherRunPlan, RestartBudgetDelayAndHangTimeoutReachEveryService) {
  RunSettings s = ParseEffectiveConfig(
      "algorithm: \"sac\"\nbayes: true\nenvs: 2\nrun_name: \"x\"\nruns_dir: \"/tmp/r\"\n"
      "task: \"FetchReach\"\n");
  s.run_name = "x";
  LaunchOptions o;
  o.build_dir = "/b";
  o.sims = 2;
  o.dashboard = true;
  o.cpus = "off";
  o.max_restarts = 7;
  o.restart_delay_s = 2.5;
  o.hang_timeout_s = 42.0;
  const RunPlan plan = MakeRunPlan(o, s);
  ASSERT_EQ(plan.services.size(), 5u);  // logger, 2 sims, uncertainty, render
  for (const ServiceSpec& spec : plan.services) {
    EXPECT_TRUE(spec.restart) << spec.name;
    EXPECT_EQ(spec.max_restarts, 7) << spec.name;
    EXPECT_EQ(spec.restart_delay_s, 2.5) << spec.name;
    EXPECT_FALSE(spec.heartbeat_service.empty()) << spec.name;
    EXPECT_EQ(spec.hang_timeout_s, 42.0) << spec.name;
  }
  EXPECT_FALSE(plan.agent.restart);  // killed as hung, never restarted: the run resumes
  EXPECT_EQ(plan.agent.heartbeat_service, "bdrl-agent");
  EXPECT_EQ(plan.agent.hang_timeout_s, 42.0);
  EXPECT_FALSE(plan.dashboard.restart);
  EXPECT_EQ(plan.dashboard.hang_timeout_s, 0.0);
}

TEST(LauncherRunPlan, EveryServiceSharesTheRunIdAndFolder) {
  const std::string yaml =
      "algorithm: \"sac\"  # ddpg, td3, sac or ppo\nbayes: true\nenvs: 4\nenv_id_offset: 2\n"
      "episodes: 200\nher: true\nher_k: 4\nrecord_every: 10\nrun_name: \"\"\n"
      "runs_dir: \"/tmp/r\"\nseed: 7\ntask: \"FetchPush\"\nsac.tau: 0.05\n"
      "energy_priority: 0.8\ncheckpoint_every: 25\nrender.nice: 5  # nice value\n"
      "render.max_queue: 64\n";
  RunSettings s = ParseEffectiveConfig(yaml);
  EXPECT_EQ(s.task, "FetchPush");
  EXPECT_TRUE(s.bayes && s.her && s.record);
  EXPECT_EQ(s.seed, 7);
  s.run_name = "FetchPush__sac_bayes__7__20240102-030405";
  LaunchOptions o;
  o.build_dir = "/b";
  o.sims = 2;
  o.agent_args = {"--config", "c.yaml", "--bayes", "on"};
  o.lcm_url = "udpm://239.255.76.67:7701?ttl=0";
  const RunPlan plan = MakeRunPlan(o, s);
  EXPECT_EQ(plan.run_dir, "/tmp/r/" + s.run_name);
  std::vector<std::string> names;
  for (const auto& spec : plan.services) {
    names.push_back(spec.name);
    EXPECT_EQ(spec.log_path, plan.run_dir + "/logs/" + spec.name + ".log");
    ASSERT_EQ(spec.env.size(), 2u);
    EXPECT_EQ(spec.env[0].second, o.lcm_url);
    // Every child is named the run's key file.
    EXPECT_EQ(spec.env[1], std::make_pair(std::string(kKeyFileEnv), plan.run_dir + "/run.key"));
    bool has_id = false;
    for (size_t k = 0; k + 1 < spec.argv.size(); ++k) {
      has_id |= spec.argv[k] == "--run-id" && spec.argv[k + 1] == s.run_name;
    }
    EXPECT_TRUE(has_id) << spec.name;
  }
  EXPECT_EQ(names, (std::vector<std::string>{"bdrl-logger", "bdrl-sim#0", "bdrl-sim#1",
                                             "bdrl-uncertainty", "bdrl-render"}));
  EXPECT_EQ(plan.key_file, plan.run_dir + "/run.key");
  EXPECT_EQ(plan.agent.env, plan.services[0].env);
  // --no-auth: no key file, and an empty $BDRL_KEY_FILE so no child inherits one.
  o.auth = false;
  const RunPlan untagged = MakeRunPlan(o, s);
  EXPECT_TRUE(untagged.key_file.empty());
  for (const auto& spec : untagged.services) {
    EXPECT_EQ(spec.env.back(), std::make_pair(std::string(kKeyFileEnv), std::string()));
  }
  EXPECT_EQ(plan.services[2].argv,
            (std::vector<std::string>{"/b/sim_service/bdrl-sim", "--task", "FetchPush", "--envs",
                                      "2", "--id-offset", "4", "--run-id", s.run_name}));
  // bdrl-render's settings are the config's render.* keys.
  EXPECT_EQ(plan.services[4].argv,
            (std::vector<std::string>{"/b/render_service/bdrl-render", "--out-dir", "/tmp/r",
                                      "--run-id", s.run_name, "--nice", "5", "--max-queue", "64"}));
  // bdrl-uncertainty takes its settings from the run's config.yaml, its files from the plan.
  const std::vector<std::string>& u = plan.services[3].argv;
  const auto after = [&](const std::string& flag) {
    const auto it = std::find(u.begin(), u.end(), flag);
    return it == u.end() || it + 1 == u.end() ? std::string() : *(it + 1);
  };
  EXPECT_EQ(after("--config"), plan.run_dir + "/config.yaml");
  EXPECT_EQ(after("--checkpoint"), plan.run_dir + "/bayes.bnn");
  EXPECT_EQ(after("--init-from"), "");  // not a resumed run
  for (const char* flag : {"--her-k", "--seed", "--lockstep", "--energy-priority", "--task"}) {
    EXPECT_EQ(std::find(u.begin(), u.end(), flag), u.end()) << flag << " is the config's";
  }
  EXPECT_EQ(plan.agent.argv.back(), "run_name=" + s.run_name);
  // The agent waits for a silent bdrl-sim as long as the launcher may take to replace it.
  const std::vector<std::string>& a = plan.agent.argv;
  const auto outage = std::find(a.begin(), a.end(), "--sim-outage");
  ASSERT_NE(outage, a.end());
  ASSERT_NE(outage + 1, a.end());
  EXPECT_DOUBLE_EQ(std::stod(*(outage + 1)), o.hang_timeout_s + o.restart_delay_s + kSimStartS);
  o.hang_timeout_s = 5.0;
  o.restart_delay_s = 2.0;
  EXPECT_DOUBLE_EQ(SimOutageWait(o), 17.0);
  o.agent_args.push_back("--sim-outage=3");
  const RunPlan own = MakeRunPlan(o, s);
  EXPECT_EQ(std::count_if(own.agent.argv.begin(), own.agent.argv.end(),
                          [](const std::string& x) { return x.rfind("--sim-outage", 0) == 0; }),
            1);
  o.agent_args.pop_back();
  EXPECT_FALSE(plan.agent.restart);
  EXPECT_TRUE(plan.dashboard.argv.empty());

  // An evaluation of a finished run (reproduce.sh: --resume DIR --eval N under a new run name)
  // must use that run's trained B_phi, not an untrained one in its own folder.
  for (const auto& args : {std::vector<std::string>{"--resume", "/tmp/r/done", "--eval", "300"},
                           std::vector<std::string>{"--resume=/tmp/r/done", "--eval", "300"}}) {
    o.agent_args = args;
    const RunPlan resumed = MakeRunPlan(o, s);
    const std::vector<std::string>& argv = resumed.services[3].argv;
    const auto it = std::find(argv.begin(), argv.end(), "--init-from");
    ASSERT_NE(it, argv.end());
    ASSERT_NE(it + 1, argv.end());
    EXPECT_EQ(*(it + 1), "/tmp/r/done/bayes.bnn");
    EXPECT_NE(std::find(argv.begin(), argv.end(), resumed.run_dir + "/bayes.bnn"), argv.end());
  }

  s.bayes = false;
  o.render = false;
  o.sims = 1;
  const RunPlan plain = MakeRunPlan(o, s);
  ASSERT_EQ(plain.services.size(), 2u);  // logger and one sim
  EXPECT_THROW(ParseEffectiveConfig("seed: 1\n"), std::runtime_error);
}

TEST(LauncherRunPlan, RenderKeysDefaultAndBadValuesAreNamed) {
  const std::string base = "task: \"FetchReach\"\nalgorithm: \"sac\"\n";
  RunSettings s = ParseEffectiveConfig(base);
  EXPECT_EQ(s.render.nice, 10);
  EXPECT_EQ(s.render.max_queue, 256);
  s.run_name = "r";
  LaunchOptions o;
  o.build_dir = "/b";
  const RunPlan plan = MakeRunPlan(o, s);
  const std::vector<std::string>& render = plan.services.back().argv;
  ASSERT_EQ(render.front(), "/b/render_service/bdrl-render");
  EXPECT_EQ(std::vector<std::string>(render.end() - 4, render.end()),
            (std::vector<std::string>{"--nice", "10", "--max-queue", "256"}));
  // Another service's section and keys the launcher does not read are the agent's to check.
  EXPECT_NO_THROW(ParseEffectiveConfig(base + "uncertainty.mc_samples: 20\nsac.tau: 0.05\n"));
  for (const auto& [text, key] : std::vector<std::pair<std::string, std::string>>{
           {"seed: seven\n", "'seed'"},
           {"envs: 2.5\n", "'envs'"},
           {"bayes: maybe\n", "'bayes'"},
           {"render.nice: 40\n", "'render.nice'"},
           {"render.max_queue: 0\n", "'render.max_queue'"},
           {"render.bogus: 1\n", "'render.bogus'"},
           {"task: [\n", "effective config"}}) {
    try {
      ParseEffectiveConfig(base + text);
      ADD_FAILURE() << "accepted " << text;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
}

TEST(LauncherCpuPlacement, ParsesListsAndPlacesTheLockstepOnOneCpu) {
  EXPECT_EQ(ParseCpuList("3"), (std::vector<int>{3}));
  EXPECT_EQ(ParseCpuList("4,0-2,1"), (std::vector<int>{0, 1, 2, 4}));
  EXPECT_EQ(FormatCpuList({0, 1, 2, 4, 6, 7}), "0-2,4,6-7");
  for (const char* bad : {"", "1,", "a", "3-1", "-2", "1-x", "99999"}) {
    try {
      ParseCpuList(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("'") + bad + "'"), std::string::npos)
          << e.what();
    }
  }
  const std::vector<int> two{0, 1}, four{0, 1, 2, 3};
  CpuPlacement p = PlaceCpus("auto", 1, two);
  EXPECT_EQ(p.lockstep, (std::vector<int>{1}));
  EXPECT_EQ(p.others, (std::vector<int>{0}));
  p = PlaceCpus("auto", 2, four);  // parallel sims: nothing pinned
  EXPECT_TRUE(p.lockstep.empty() && p.others.empty());
  p = PlaceCpus("auto", 1, {5});  // one CPU: nothing to separate
  EXPECT_TRUE(p.lockstep.empty() && p.others.empty());
  p = PlaceCpus("off", 1, four);
  EXPECT_TRUE(p.lockstep.empty() && p.others.empty());
  p = PlaceCpus("2", 3, four);  // an explicit list pins every sim, as asked
  EXPECT_EQ(p.lockstep, (std::vector<int>{2}));
  EXPECT_EQ(p.others, (std::vector<int>{0, 1, 3}));
  p = PlaceCpus("0-1", 1, two);  // nothing left: the others share the allowed CPUs
  EXPECT_EQ(p.others, two);
  EXPECT_THROW(PlaceCpus("7", 1, two), std::invalid_argument);  // not allowed here

  RunSettings s;
  s.task = "FetchReach";
  s.algorithm = "sac";
  s.bayes = true;
  s.run_name = "r";
  s.envs = 4;
  LaunchOptions o;
  o.build_dir = "/b";
  o.allowed_cpus = two;
  const RunPlan plan = MakeRunPlan(o, s);
  for (const auto& spec : plan.services) {
    const bool lockstep = spec.name == "bdrl-sim#0";
    if (spec.name == "bdrl-uncertainty") {
      // Serves on the agent's CPU, trains on the other one; the process may use both.
      EXPECT_EQ(spec.cpus, two);
      const std::vector<std::string> tail(spec.argv.end() - 4, spec.argv.end());
      EXPECT_EQ(tail, (std::vector<std::string>{"--serve-cpus", "1", "--train-cpus", "0"}));
      continue;
    }
    EXPECT_EQ(spec.cpus, lockstep ? std::vector<int>{1} : std::vector<int>{0}) << spec.name;
  }
  EXPECT_EQ(plan.agent.cpus, (std::vector<int>{1}));
  o.cpus = "bogus";
  EXPECT_THROW(MakeRunPlan(o, s), std::invalid_argument);
}

TEST(LauncherSupervisor, ChildRunsWithTheAffinityItsSpecNames) {
  const std::vector<int> allowed = AllowedCpus();
  ASSERT_FALSE(allowed.empty());
  const std::string path = ::testing::TempDir() + "bdrl_affinity_" + std::to_string(getpid());
  Supervisor sup;
  ServiceSpec spec = Shell("pinned", "grep Cpus_allowed_list /proc/self/status > " + path);
  spec.cpus = {allowed.back()};
  const size_t i = sup.Add(spec);
  sup.Start(i);
  PollUntil(sup, [&] { return !sup.running(i); });
  ASSERT_FALSE(sup.running(i));
  std::ifstream in(path);
  std::string key, value;
  in >> key >> value;
  EXPECT_EQ(key, "Cpus_allowed_list:");
  EXPECT_EQ(value, std::to_string(allowed.back()));
  std::remove(path.c_str());
  EXPECT_EQ(AllowedCpus(), allowed);  // the parent keeps its own affinity
}

// A renderer-like process: two threads at nice 10 on one CPU, as bdrl-render's render thread
// puts itself. PromoteProcess gives both nice 0 and every allowed CPU.
TEST(PromoteProcessTest, EveryThreadGetsNiceZeroAndTheCpus) {
  const std::vector<int> allowed = AllowedCpus();
  int ready[2], release[2];
  ASSERT_EQ(pipe(ready), 0);
  ASSERT_EQ(pipe(release), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    const auto lower = [&] {
      setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), 10);
      PinThisThread({allowed.front()});
      const char c = 'r';
      if (write(ready[1], &c, 1) != 1) _exit(2);
      char x;
      while (read(release[0], &x, 1) < 0) {
      }
    };
    std::thread other(lower);
    lower();
    other.join();
    _exit(0);
  }
  char buf[2];
  size_t got = 0;
  while (got < 2) {
    const ssize_t n = read(ready[0], buf + got, 2 - got);
    ASSERT_GT(n, 0);
    got += static_cast<size_t>(n);
  }
  std::string error;
  const bool ok = PromoteProcess(child, allowed, &error);
  std::vector<int> tids;
  for (const auto& t :
       std::filesystem::directory_iterator("/proc/" + std::to_string(child) + "/task")) {
    tids.push_back(std::stoi(t.path().filename().string()));
  }
  std::vector<int> nice, cpus;
  for (int tid : tids) {
    errno = 0;
    nice.push_back(getpriority(PRIO_PROCESS, static_cast<id_t>(tid)));
    cpu_set_t set;
    CPU_ZERO(&set);
    cpus.push_back(sched_getaffinity(tid, sizeof(set), &set) == 0 ? CPU_COUNT(&set) : -1);
  }
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  for (int fd : {ready[0], ready[1], release[0], release[1]}) close(fd);
  ASSERT_EQ(tids.size(), 2u);
  if (geteuid() != 0) {  // lowering a nice value needs CAP_SYS_NICE
    EXPECT_FALSE(ok);
    EXPECT_NE(error.find("setpriority"), std::string::npos) << error;
    return;
  }
  EXPECT_TRUE(ok) << error;
  for (size_t i = 0; i < tids.size(); ++i) {
    EXPECT_EQ(nice[i], 0) << "thread " << tids[i];
    EXPECT_EQ(cpus[i], static_cast<int>(allowed.size())) << "thread " << tids[i];
  }
  EXPECT_FALSE(PromoteProcess(child, allowed, &error)) << "a process that is gone";
}

}  // namespace
}  // namespace bdrl::launcher
