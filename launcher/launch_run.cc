#include "launcher/launch_run.h"

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <set>
#include <vector>

#include "bdrl/sim_state_t.hpp"
#include "common/clock.h"
#include "common/cpu_list.h"
#include "common/heartbeat.h"
#include "common/lcm_bus.h"
#include "common/message_tag.h"
#include "common/run_identity.h"
#include "common/signals.h"
#include "launcher/cpu_placement.h"
#include "logger/record_ledger.h"
#include "sim_service/sim_protocol.h"

namespace bdrl::launcher {
namespace {

using Kind = SupervisorEvent::Kind;

int ExitCode(int wait_status) { return WIFEXITED(wait_status) ? WEXITSTATUS(wait_status) : 1; }
bool Succeeded(int wait_status) { return WIFEXITED(wait_status) && WEXITSTATUS(wait_status) == 0; }

// The plan's service of this name, SIZE_MAX when the plan has none.
size_t FindService(const RunPlan& plan, const std::string& name) {
  for (size_t i = 0; i < plan.services.size(); ++i) {
    if (plan.services[i].name == name) return i;
  }
  return SIZE_MAX;
}

// The effective configuration bdrl-agent `argv` prints (--print-config) into *yaml; false, with
// *rc the agent's exit code, when the agent rejects the options.
bool PrintAgentConfig(std::vector<std::string> argv, std::string* yaml, int* rc) {
  argv.push_back("--print-config");
  const int status = RunCapture(argv, yaml);
  if (Succeeded(status)) return true;
  spdlog::error("bdrl-agent rejected the options ({})", DescribeStatus(status));
  *rc = ExitCode(status);
  return false;
}

}  // namespace

void HeartbeatBook::Add(const heartbeat_t& b) {
  if (!b.run_id.empty() && b.run_id != run_id) return;
  beats[{b.service, b.pid}] = b;
}

int64_t HeartbeatBook::Counter(const heartbeat_t& b, const std::string& name) {
  for (int i = 0; i < b.num_counters; ++i) {
    if (b.counter_names[static_cast<size_t>(i)] == name) {
      return b.counter_values[static_cast<size_t>(i)];
    }
  }
  return 0;
}

const heartbeat_t* HeartbeatBook::Find(const std::string& service, int pid) const {
  const auto it = beats.find({service, pid});
  return it == beats.end() ? nullptr : &it->second;
}

std::string ExeBuildDir() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("build") : exe.parent_path().parent_path().string();
}

RunController::RunController(RunControlOptions options) : options_(std::move(options)) {}

RunController::~RunController() = default;

int RunController::Run() {
  int rc = 0;
  if (!ResolveSettings(&rc)) return rc;
  if (options_.print_run_name) {
    std::printf("%s\n", settings_.run_name.c_str());
    return 0;
  }
  plan_ = MakeRunPlan(options_.launch, settings_);
  std::filesystem::create_directories(plan_.logs_dir);
  if (!options_.run_dir_file.empty()) std::ofstream(options_.run_dir_file) << plan_.run_dir << "\n";
  // A new key for every launch, before any child could need it.
  if (!plan_.key_file.empty()) {
    CreateKeyFile(plan_.key_file);
  } else {
    unsetenv(kKeyFileEnv);  // so the launcher's own bus takes none either
  }
  if (!WriteRunConfig(&rc)) return rc;
  SetUpLogging();
  bus_ = std::make_unique<LcmBus>(options_.launch.lcm_url);
  if (!plan_.key_file.empty()) bus_->UseKeyFile(plan_.key_file);
  spdlog::info("message tags {}",
               plan_.key_file.empty()
                   ? std::string("off (--no-auth): messages are not authenticated")
                   : "on: HMAC-SHA256 with the key in " + plan_.key_file);
  book_.run_id = plan_.run_name;
  videos_at_start_ = IndexedVideos();
  Subscribe();
  AddServices();
  if (!StartServices()) {
    sup_.StopAll();
    return 1;
  }
  rc = RunAgent();
  DrainRenderer(rc);
  for (const auto& name : sup_.StopAll()) spdlog::info("stopped {}", name);
  if (rc == 0) ReportVideos();
  const bool summary = std::filesystem::exists(plan_.run_dir + "/summary.json");
  std::string records;
  if (rc == 0 && !CheckRecords(&records)) {
    spdlog::error("run folder {}: NOT complete: {}", plan_.run_dir, records);
    rc = kRecordsShortExit;
  } else {
    spdlog::info("run folder {}: {}{}", plan_.run_dir,
                 summary ? "complete (summary.json written" : "no summary.json (run not finished",
                 records.empty() ? ")" : "; " + records + ")");
  }
  spdlog::info(
      "dropped {} message(s) without a valid tag; rejected {} heartbeat(s) claiming a "
      "child's pid",
      bus_->bad_tag(), gate_.rejected());
  std::printf("run_dir=%s\n", plan_.run_dir.c_str());
  return rc;
}

// The agent's effective configuration decides task, algorithm, seed, Bayes and run folder.
bool RunController::ResolveSettings(int* rc) {
  const LaunchOptions& o = options_.launch;
  std::vector<std::string> probe{o.build_dir + "/agent_service/bdrl-agent"};
  probe.insert(probe.end(), o.agent_args.begin(), o.agent_args.end());
  std::string yaml;
  if (!PrintAgentConfig(probe, &yaml, rc)) return false;
  settings_ = ParseEffectiveConfig(yaml);
  // --run-name, else a name with --run-tag, else the config's run_name (a resumed run keeps
  // its own), else a name tagged with the start time.
  if (!options_.run_name.empty()) {
    settings_.run_name = options_.run_name;
  } else if (options_.run_tag_set || settings_.run_name.empty()) {
    settings_.run_name =
        MakeRunName(settings_.task, settings_.algorithm, settings_.bayes, settings_.seed,
                    options_.run_tag_set ? options_.run_tag : RunStamp(std::time(nullptr)));
  }
  return true;
}

// The run's config.yaml before any service starts: the agent's effective configuration under
// the run's name (the agent writes the same bytes again), which bdrl-uncertainty reads.
bool RunController::WriteRunConfig(int* rc) {
  std::string run_yaml;
  if (!PrintAgentConfig(plan_.agent.argv, &run_yaml, rc)) return false;
  WriteFileAtomically(plan_.run_dir + "/config.yaml", run_yaml);
  return true;
}

void RunController::SetUpLogging() {
  console_ = std::make_shared<spdlog::sinks::stderr_sink_mt>();
  auto file = std::make_shared<spdlog::sinks::basic_file_sink_mt>(plan_.logs_dir + "/launch.log");
  auto logger = std::make_shared<spdlog::logger>("launch", spdlog::sinks_init_list{console_, file});
  logger->set_pattern("[%H:%M:%S] [launch] %^%l%$ %v");
  logger->flush_on(spdlog::level::info);
  spdlog::set_default_logger(logger);
  spdlog::info("run {} in {} ({} {} on {}, Bayes {}, {} episodes)", plan_.run_name, plan_.run_dir,
               settings_.algorithm, settings_.her ? "+ HER" : "", settings_.task,
               settings_.bayes ? "on" : "off", settings_.episodes);
  spdlog::info("{}", plan_.cpu_placement);
}

void RunController::Subscribe() {
  bus_->Subscribe<heartbeat_t>(
      kHeartbeatChannel, [this](const std::string&, const heartbeat_t& b) { OnHeartbeat(b); },
      nullptr, 200);
  bus_->Subscribe<sim_state_t>(
      sim::kSimStateChannel,
      [this](const std::string&, const sim_state_t& st) {
        if (st.last && st.run_id == plan_.run_name) ++recorded_;
      },
      nullptr, 200);
}

void RunController::OnHeartbeat(const heartbeat_t& b) {
  const size_t child = sup_.IndexOf(static_cast<pid_t>(b.pid));
  if (child == SIZE_MAX) return;  // not ours: another run's, or a test's listener
  const HeartbeatGate::Verdict verdict =
      gate_.Check(b, plan_.run_name, sup_.spec(child).heartbeat_service);
  if (verdict != HeartbeatGate::Verdict::kAccepted) {
    const double now = MonotonicSeconds();
    if (now - gate_logged_s_ >= 10.0) {
      spdlog::warn("rejected a heartbeat with the pid of {} ({}); {} so far", sup_.spec(child).name,
                   HeartbeatGate::Describe(verdict), gate_.rejected());
      gate_logged_s_ = now;
    }
    return;
  }
  book_.Add(b);
  sup_.MarkAlive(static_cast<pid_t>(b.pid), MonotonicSeconds());
  if (child == render_) {
    // A new renderer's first beat: it has subscribed, so what is recorded from now on is its
    // own; what the old one had not finished is lost.
    if (render_pid_ != 0 && b.pid != render_pid_) OnRendererRestarted(render_pid_);
    render_pid_ = b.pid;
  }
}

int64_t RunController::RendererDone(int pid) const {
  const auto* b = book_.Find("bdrl-render", pid);
  if (b == nullptr) return 0;
  return HeartbeatBook::Counter(*b, "episodes_rendered") +
         HeartbeatBook::Counter(*b, "episodes_dropped") +
         HeartbeatBook::Counter(*b, "render_error") +
         HeartbeatBook::Counter(*b, "incomplete_episodes");
}

void RunController::OnRendererRestarted(int old_pid) {
  const int64_t lost = std::max<int64_t>(0, recorded_ - render_base_ - RendererDone(old_pid));
  if (lost > 0) {
    spdlog::warn(
        "bdrl-render restarted: {} recorded episode(s) it had not rendered are left "
        "for the run's LCM log",
        lost);
  }
  videos_lost_ += lost;
  render_base_ = recorded_;
}

void RunController::AddServices() {
  for (const auto& spec : plan_.services) sup_.Add(spec);
  agent_ = sup_.Add(plan_.agent);
  dash_ = plan_.dashboard.argv.empty() ? SIZE_MAX : sup_.Add(plan_.dashboard);
  render_ = FindService(plan_, "bdrl-render");
}

// The services, then their heartbeats (each from the pid the launcher started).
bool RunController::StartServices() {
  for (size_t i = 0; i < plan_.services.size(); ++i) {
    sup_.Start(i);
    spdlog::info("started {} (pid {}), log {}", sup_.spec(i).name, sup_.pid(i),
                 sup_.spec(i).log_path);
  }
  const double deadline = MonotonicSeconds() + options_.heartbeat_timeout_s;
  std::set<size_t> waiting;
  for (size_t i = 0; i < plan_.services.size(); ++i) waiting.insert(i);
  while (!waiting.empty() && !StopRequested() && gave_up_ < 0) {
    if (MonotonicSeconds() > deadline) {
      for (size_t i : waiting)
        spdlog::error("no heartbeat from {} within {:.0f} s (see {})", sup_.spec(i).name,
                      options_.heartbeat_timeout_s, sup_.spec(i).log_path);
      return false;
    }
    Pump();
    for (auto it = waiting.begin(); it != waiting.end();) {
      const auto& spec = sup_.spec(*it);
      const bool up = sup_.running(*it) && book_.Find(spec.heartbeat_service, sup_.pid(*it));
      it = up ? waiting.erase(it) : std::next(it);
    }
  }
  return true;
}

// Runs the agent (and the dashboard) to its end; returns the run's exit code so far.
int RunController::RunAgent() {
  int rc = 0;
  if (!StopRequested() && gave_up_ < 0) {
    spdlog::info("all services beating; starting bdrl-agent (log {})", plan_.agent.log_path);
    // The agent writes a new one at its end; an earlier process's must not stand in for it.
    std::filesystem::remove(plan_.run_dir + "/records.json");
    sup_.Start(agent_);
    if (dash_ != SIZE_MAX) {
      console_->set_level(spdlog::level::off);  // the dashboard owns the terminal
      sup_.Start(dash_);
    }
    double next_progress = MonotonicSeconds() + options_.progress_s;
    while (!StopRequested() && gave_up_ < 0 && sup_.running(agent_)) {
      Pump();
      if (dash_ != SIZE_MAX && !sup_.running(dash_) && console_->level() == spdlog::level::off) {
        console_->set_level(spdlog::level::info);
        spdlog::info("dashboard closed; the run goes on (Ctrl-C stops it)");
      }
      const double now = MonotonicSeconds();
      if (now >= next_progress && console_->level() != spdlog::level::off) {
        next_progress = now + options_.progress_s;
        const auto* b = book_.Find("bdrl-agent", sup_.pid(agent_));
        spdlog::info("bdrl-agent: {} of {} episodes", b ? b->message : "starting",
                     settings_.episodes);
      }
    }
    if (!sup_.running(agent_) && !StopRequested()) {
      const int status = sup_.last_status(agent_);
      rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      (rc == 0 ? spdlog::info("bdrl-agent finished ({})", DescribeStatus(status))
               : spdlog::error("bdrl-agent failed ({}), see {}", DescribeStatus(status),
                               plan_.agent.log_path));
    }
  }
  if (StopRequested()) {
    spdlog::info("signal {}: stopping the run", StopSignal());
    rc = 128 + StopSignal();
  } else if (gave_up_ >= 0) {
    rc = 1;
  }
  if (dash_ != SIZE_MAX) sup_.Stop(dash_);
  console_->set_level(spdlog::level::info);
  if (sup_.running(agent_)) sup_.Stop(agent_);
  return rc;
}

// After a successful run (rc 0), lets bdrl-render finish the queued videos (it drops its queue
// when stopped).
void RunController::DrainRenderer(int rc) {
  if (render_ == SIZE_MAX || rc != 0 || !settings_.record || !sup_.running(render_)) return;
  const double start = MonotonicSeconds();
  // Given up only when no video is finished for drain_timeout_s: a loaded machine renders
  // slower, and every video it still finishes is one the user keeps.
  double until = start + options_.drain_timeout_s;
  int64_t done = 0;
  std::string error;
  if (!PromoteProcess(sup_.pid(render_), AllowedCpus(), &error)) {
    spdlog::info("bdrl-render keeps its nice value and CPUs for the last videos ({})", error);
  }
  // What the running renderer owes: the episodes recorded since it started.
  const auto owed = [this] { return recorded_ - render_base_; };
  done = RendererDone(sup_.pid(render_));
  const int64_t done_at_start = done;
  double shown = start;
  while (MonotonicSeconds() < until && !StopRequested()) {
    Pump();
    const int64_t before = done;
    done = RendererDone(sup_.pid(render_));
    if (done >= owed()) break;
    if (done > before) until = MonotonicSeconds() + options_.drain_timeout_s;
    // The drain in the open, every 5 s: what is done, and the time left at the drain's own rate.
    const double now = MonotonicSeconds();
    if (now - shown >= 5.0) {
      const double rate = static_cast<double>(done - done_at_start) / (now - start);
      const std::string left = rate > 0 ? ", about " +
                                              std::to_string(static_cast<int>(std::ceil(
                                                  static_cast<double>(owed() - done) / rate))) +
                                              " s left"
                                        : "";
      spdlog::info("bdrl-render: finishing the videos, {} of {} done{}", done, owed(), left);
      shown = now;
    }
  }
  const std::string lost =
      videos_lost_ > 0
          ? "; " + std::to_string(videos_lost_) +
                " recorded before a restart of bdrl-render are left for the run's LCM log"
          : "";
  spdlog::info("bdrl-render: {} of {} recorded episodes done{}", done, owed(), lost);
}

int64_t RunController::IndexedVideos() const {
  std::ifstream in(plan_.run_dir + "/videos/index.csv");
  int64_t rows = -1;  // the header
  for (std::string line; std::getline(in, line);) rows += line.empty() ? 0 : 1;
  return std::max<int64_t>(rows, 0);
}

int64_t RunController::RemakeVideos() {
  const int64_t before = NewVideos();
  spdlog::info(
      "bdrl-render: {} of {} recorded episodes have a video; making the others from the "
      "run's LCM log",
      before, recorded_);
  // At nice 0: nothing of the run competes any more.
  std::vector<std::string> argv{sup_.spec(render_).argv.front(),
                                "--from-log",
                                plan_.run_dir,
                                "--out-dir",
                                settings_.runs_dir,
                                "--run-id",
                                plan_.run_name,
                                "--nice",
                                "0"};
  std::string out;
  const int status = RunCapture(
      argv, &out, [](const std::string& line) { spdlog::info("bdrl-render: {}", line); });
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    spdlog::warn("bdrl-render --from-log ended with wait status {}", status);
  }
  return NewVideos() - before;
}

void RunController::ReportVideos() {
  if (render_ == SIZE_MAX || !settings_.record) return;
  // Dropped, failed or incomplete episodes count as done in the drain but have no video.
  const int64_t made = NewVideos() < recorded_ ? RemakeVideos() : 0;
  const int64_t have = NewVideos();
  const std::string from_log =
      made > 0 ? " (" + std::to_string(made) + " made from the run's LCM log)" : "";
  if (have < recorded_) {
    spdlog::warn("bdrl-render: {} of {} recorded episodes have a video{}; the others are lost",
                 have, recorded_, from_log);
  } else {
    spdlog::info("bdrl-render: {} of {} recorded episodes have a video{}", have, recorded_,
                 from_log);
  }
}

bool RunController::CheckRecords(std::string* verdict) {
  const std::string path = plan_.run_dir + "/records.json";
  const auto expected = logger::ReadRecordExpectation(path);
  if (!expected) {
    *verdict = "records short: bdrl-agent wrote no readable " + path +
               ", so its records cannot be checked";
    return false;
  }
  const logger::RecordAudit audit =
      logger::AuditRunRecords(plan_.run_dir, plan_.run_name, *expected);
  if (!audit.ok()) {
    *verdict = "records short: " + audit.Describe();
    return false;
  }
  *verdict = std::to_string(expected->records) +
             " records, each once in the CSVs and the event log" +
             (audit.abandoned > 0 ? ", " + std::to_string(audit.abandoned) +
                                        " rows of abandoned timelines in abandoned_*.csv"
                                  : "");
  return true;
}

// One round of LCM and supervision; reports the services' deaths, hangs and restarts (the
// agent's and the dashboard's exits are reported by RunAgent).
void RunController::Pump() {
  bus_->Handle(100);
  for (const auto& e : sup_.Poll(MonotonicSeconds())) {
    if (e.index == agent_ && e.kind == Kind::kHung) {
      spdlog::error(
          "bdrl-agent sent no heartbeat for {:.0f} s: killed as hung (see {}); "
          "bdrl-launch --resume {} continues from its last checkpoint",
          sup_.spec(e.index).hang_timeout_s, sup_.spec(e.index).log_path, plan_.run_dir);
    }
    if (e.index == agent_ || e.index == dash_) continue;
    const ServiceSpec& spec = sup_.spec(e.index);
    if (e.kind == Kind::kHung) {
      spdlog::warn("{} sent no heartbeat for {:.0f} s: killed as hung (see {})", spec.name,
                   spec.hang_timeout_s, spec.log_path);
    } else if (e.kind == Kind::kExited) {
      spdlog::warn("{} died ({}); restart {} of {} in {:.0f} s (see {})", spec.name,
                   DescribeStatus(e.status), e.restarts + 1, spec.max_restarts,
                   spec.restart_delay_s, spec.log_path);
    } else if (e.kind == Kind::kRestarted) {
      spdlog::warn("restarted {} (restart {}), pid {}", spec.name, e.restarts, sup_.pid(e.index));
    } else {
      spdlog::error("{} died ({}) and has used its {} restarts: stopping the run", spec.name,
                    DescribeStatus(e.status), spec.max_restarts);
      gave_up_ = static_cast<int>(e.index);
    }
  }
}

}  // namespace bdrl::launcher
