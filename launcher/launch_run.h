// RunController: one whole run of bdrl-launch. Reads the agent's effective configuration, makes
// the run plan, starts the services and waits for their heartbeats, runs bdrl-agent (and
// bdrl-dashboard), restarts a service that dies, lets bdrl-render finish the recorded videos,
// checks the run folder's records against the agent's count and reports the run folder. The LCM
// side of the launcher; bdrl_launcher below it has no LCM.
#pragma once

#include <cstddef>
#include <map>
#include <memory>
#include <string>
#include <utility>

#include "bdrl/heartbeat_t.hpp"
#include "launcher/heartbeat_gate.h"
#include "launcher/run_plan.h"
#include "launcher/supervisor.h"

namespace spdlog {
class logger;
namespace sinks {
class sink;
}  // namespace sinks
}  // namespace spdlog

namespace bdrl {
class LcmBus;
}  // namespace bdrl

namespace bdrl::launcher {

// Exit status of a run whose agent succeeded but whose run folder lacks records, or holds some
// twice (episodes.csv, evaluation.csv or the event log against the agent's records.json).
inline constexpr int kRecordsShortExit = 4;

struct RunControlOptions {
  LaunchOptions launch;
  std::string run_name, run_tag, run_dir_file;
  bool run_tag_set = false, print_run_name = false;
  double heartbeat_timeout_s = 60.0, drain_timeout_s = 60.0, progress_s = 10.0;
};

// The newest beat per (service, pid) of one run.
struct HeartbeatBook {
  std::string run_id;
  std::map<std::pair<std::string, int>, heartbeat_t> beats;
  void Add(const heartbeat_t& b);
  static int64_t Counter(const heartbeat_t& b, const std::string& name);
  const heartbeat_t* Find(const std::string& service, int pid) const;
};

// The folder holding the bdrl-* programs: two levels above this executable ("build" if unknown).
std::string ExeBuildDir();

class RunController {
 public:
  explicit RunController(RunControlOptions options);
  ~RunController();
  RunController(const RunController&) = delete;
  RunController& operator=(const RunController&) = delete;

  // The run from start to end; returns the process exit code (the agent's, 128 + signal, 1
  // when a service gave up or never beat, kRecordsShortExit). Throws on a bad plan or a failed
  // fork.
  int Run();

 private:
  // False: the agent rejected its options; *rc is then its exit code.
  bool ResolveSettings(int* rc);
  bool WriteRunConfig(int* rc);
  void SetUpLogging();
  void Subscribe();
  void AddServices();
  bool StartServices();  // false: a service sent no heartbeat in time
  int RunAgent();
  void DrainRenderer(int rc);
  // With every service stopped: when videos are missing, bdrl-render --from-log makes those that
  // no renderer finished (lost with a killed one, dropped, or not done when the drain gave up)
  // from the run's LCM log (RemakeVideos: how many it made); then the launch log says how many
  // of the recorded episodes have a video.
  void ReportVideos();
  int64_t RemakeVideos();
  // Rows of the run's videos/index.csv, and those added since this launch began.
  int64_t IndexedVideos() const;
  int64_t NewVideos() const { return IndexedVideos() - videos_at_start_; }
  // After a successful agent and every service stopped: false (with the shortfall in the launch
  // log) when the folder's records do not match the agent's records.json.
  bool CheckRecords(std::string* verdict);
  void Pump();
  // A heartbeat that claims a child's pid: into the book and a sign of life when the gate
  // passes it.
  void OnHeartbeat(const heartbeat_t& b);

  RunControlOptions options_;
  RunSettings settings_;
  RunPlan plan_;
  std::shared_ptr<spdlog::sinks::sink> console_;
  std::unique_ptr<LcmBus> bus_;
  Supervisor sup_;
  HeartbeatBook book_;
  HeartbeatGate gate_;
  double gate_logged_s_ = -1e300;
  // The first beat of a restarted bdrl-render: the episodes the one with old_pid had not
  // finished are left for RemakeVideos (and those recorded before the new one could subscribe).
  void OnRendererRestarted(int old_pid);
  // Episodes the renderer with this pid has finished (rendered, dropped, failed or found
  // incomplete), by its newest beat; 0 before any.
  int64_t RendererDone(int pid) const;

  int64_t recorded_ = 0;  // recorded episodes finished by the sims, for the render drain
  // recorded_ when the running renderer started (what it owes is recorded_ - render_base_), the
  // pid that beat last as bdrl-render, and the recorded episodes dead renderers left unrendered.
  int64_t render_base_ = 0, videos_lost_ = 0, videos_at_start_ = 0;
  int render_pid_ = 0;
  size_t agent_ = 0, dash_ = SIZE_MAX, render_ = SIZE_MAX;
  int gave_up_ = -1;
};

}  // namespace bdrl::launcher
