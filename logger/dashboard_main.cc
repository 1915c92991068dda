// bdrl-dashboard: the ncurses view of DashboardModel, on live LCM traffic or on a log file
// (--log reads it directly; a log still being written is followed as it grows). A thin shell.
#include <poll.h>
#include <sys/stat.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/clock.h"
#include "common/lcm_bus.h"
#include "common/signals.h"
#include "logger/curses_screen.h"
#include "logger/dashboard_layout.h"
#include "logger/dashboard_model.h"
#include "logger/event_log.h"

namespace {

using bdrl::logger::DashboardKey;
using bdrl::logger::DashboardModel;

constexpr const char* kDashboardChannels =
    "HEARTBEAT|AGENT_EPISODE|AGENT_TRAIN|BAYES_TRAIN|AGENT_EVAL|RENDER_VIDEO";
constexpr double kRedrawPeriodS = 0.5;  // redraw at least this often (ages, staleness)
constexpr double kMinRedrawS = 0.1;     // and at most this often for traffic

// Reads the events of a log (one file, or the rotated set `<base>.00 ...`) into the model.
// The clock of a log is its timestamps: `now` becomes the newest one read.
class LogSource {
 public:
  explicit LogSource(const std::string& path) {
    struct stat info {};
    paths_ = stat(path.c_str(), &info) == 0 ? std::vector<std::string>{path}
                                            : bdrl::logger::ListRotatedLogs(path);
    if (paths_.empty()) throw std::runtime_error("no log '" + path + "' (nor " + path + ".00)");
  }
  // Feeds every whole event not read yet; true if any.
  bool Poll(DashboardModel* model, double* now_s) {
    bool any = false;
    while (true) {
      if (!reader_) reader_ = std::make_unique<bdrl::logger::EventLogReader>(paths_[next_++]);
      while (auto event = reader_->Next()) {
        *now_s = std::max(*now_s, static_cast<double>(event->timestamp_us) * 1e-6);
        model->Feed(event->channel, event->data.data(), event->data.size(), *now_s);
        any = true;
      }
      if (next_ >= paths_.size()) return any;  // stay on the last file: it may grow
      reader_.reset();
    }
  }

 private:
  std::vector<std::string> paths_;
  size_t next_ = 0;
  std::unique_ptr<bdrl::logger::EventLogReader> reader_;
};

int RunScreen(DashboardModel& model, const std::string& source,
              const std::function<bool(double*)>& poll_source, int source_fd) {
  bdrl::logger::CursesScreen screen;
  double now_s = 0;
  double last_draw = -1e300;
  bool dirty = true;
  while (!bdrl::StopRequested()) {
    pollfd fds[2] = {{STDIN_FILENO, POLLIN, 0}, {source_fd, POLLIN, 0}};
    // SIGWINCH interrupts poll (EINTR): fall through to read KEY_RESIZE.
    poll(fds, source_fd >= 0 ? 2 : 1, 200);
    if (poll_source(&now_s)) dirty = true;
    bool pressed = false;
    for (DashboardKey key = screen.ReadKey(); key != DashboardKey::kNone; key = screen.ReadKey()) {
      if (key == DashboardKey::kQuit) return 0;
      if (key == DashboardKey::kNextRun) model.SelectNextRun();
      pressed = true;
    }
    // Keys and resizes redraw at once; traffic at most every kMinRedrawS.
    const double wall = bdrl::MonotonicSeconds();
    if (pressed || (dirty && wall - last_draw >= kMinRedrawS) ||
        wall - last_draw >= kRedrawPeriodS) {
      screen.Draw(LayoutDashboard(model, now_s, screen.width(), screen.height(), source));
      last_draw = wall;
      dirty = false;
    }
  }
  return 0;
}

void PrintScreen(const DashboardModel& model, double now_s, int width, int height,
                 const std::string& source) {
  for (const auto& line : LayoutDashboard(model, now_s, width, height, source)) {
    std::printf("%s\n", line.text.c_str());
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bdrl-dashboard: service health and learning progress, live or from a log"};
  bdrl::logger::DashboardOptions options;
  std::string log_path, url;
  bool dump = false;
  int width = 80, height = 24;
  app.add_option("--log", log_path, "read this LCM log (or the rotated set FILE.00, .01 ...)");
  app.add_option("--lcm-url", url, "LCM URL for live mode (default: $LCM_DEFAULT_URL)");
  app.add_option("--run-id", options.run_filter, "show only this run");
  app.add_option("--target-episodes", options.target_episodes, "episodes of the run, for ETA")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--window", options.moving_average_window, "moving-average window, episodes")
      ->check(CLI::Range(1, 100000));
  app.add_flag("--dump", dump, "print one screen of the log to stdout and exit (no ncurses)");
  app.add_option("--width", width, "--dump: columns")->check(CLI::Range(20, 1000));
  app.add_option("--height", height, "--dump: rows")->check(CLI::Range(5, 1000));
  CLI11_PARSE(app, argc, argv);

  bdrl::InstallStopHandlers();
  DashboardModel model(options);
  try {
    if (!log_path.empty()) {
      LogSource log(log_path);
      if (dump) {
        double now_s = 0;
        log.Poll(&model, &now_s);
        PrintScreen(model, now_s, width, height, "log " + log_path);
        return 0;
      }
      return RunScreen(
          model, "log " + log_path,
          [&log, &model](double* now_s) { return log.Poll(&model, now_s); }, -1);
    }
    if (dump) {
      std::fprintf(stderr, "bdrl-dashboard: --dump needs --log\n");
      return 2;
    }
    bdrl::LcmBus bus(url);
    bus.SubscribeRaw(
        kDashboardChannels,
        [&model](const std::string& channel, const void* data, int size) {
          model.Feed(channel, data, static_cast<size_t>(size), bdrl::MonotonicSeconds());
        },
        1000);
    return RunScreen(
        model, "live " + bus.url(),
        [&bus](double* now_s) {
          const bool any = bus.Handle(0) > 0;
          *now_s = bdrl::MonotonicSeconds();
          return any;
        },
        bus.fileno());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bdrl-dashboard: %s\n", e.what());
    return 1;
  }
}
