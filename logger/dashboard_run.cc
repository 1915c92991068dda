#include "logger/dashboard_run.h"

#include <poll.h>
#include <unistd.h>

#include <cstdio>
#include <exception>
#include <string>

#include "common/clock.h"
#include "common/lcm_bus.h"
#include "common/signals.h"
#include "logger/curses_screen.h"
#include "logger/dashboard_layout.h"
#include "logger/dashboard_source.h"

namespace bdrl::logger {
namespace {

constexpr const char* kDashboardChannels =
    "HEARTBEAT|AGENT_EPISODE|AGENT_TRAIN|BAYES_TRAIN|AGENT_EVAL|RENDER_VIDEO";
constexpr double kRedrawPeriodS = 0.5;  // redraw at least this often (ages, staleness)
constexpr double kMinRedrawS = 0.1;     // and at most this often for traffic
constexpr int kLiveQueueCapacity = 1000;

// Live traffic: the model's clock is this process's monotonic clock.
class LiveSource : public DashboardSource {
 public:
  LiveSource(const std::string& url, DashboardModel* model) : bus_(url) {
    bus_.SubscribeRaw(
        kDashboardChannels,
        [model](const std::string& channel, const void* data, int size) {
          model->Feed(channel, data, static_cast<size_t>(size), MonotonicSeconds());
        },
        kLiveQueueCapacity);
  }
  bool Poll(DashboardModel*, double* now_s) override {
    const bool any = bus_.Handle(0) > 0;
    *now_s = MonotonicSeconds();
    return any;
  }
  int fd() const override { return bus_.fileno(); }
  std::string name() const override { return "live " + bus_.url(); }

 private:
  LcmBus bus_;
};

int RunScreen(DashboardModel& model, DashboardSource& source) {
  CursesScreen screen;
  const std::string title_source = source.name();
  double now_s = 0;
  double last_draw = -1e300;
  bool dirty = true;
  while (!StopRequested()) {
    pollfd fds[2] = {{STDIN_FILENO, POLLIN, 0}, {source.fd(), POLLIN, 0}};
    // SIGWINCH interrupts poll (EINTR): fall through to read KEY_RESIZE.
    poll(fds, source.fd() >= 0 ? 2 : 1, 200);
    if (source.Poll(&model, &now_s)) dirty = true;
    bool pressed = false;
    for (DashboardKey key = screen.ReadKey(); key != DashboardKey::kNone; key = screen.ReadKey()) {
      if (key == DashboardKey::kQuit) return 0;
      if (key == DashboardKey::kNextRun) model.SelectNextRun();
      pressed = true;
    }
    // Keys and resizes redraw at once; traffic at most every kMinRedrawS.
    const double wall = MonotonicSeconds();
    if (pressed || (dirty && wall - last_draw >= kMinRedrawS) ||
        wall - last_draw >= kRedrawPeriodS) {
      screen.Draw(LayoutDashboard(model, now_s, screen.width(), screen.height(), title_source));
      last_draw = wall;
      dirty = false;
    }
  }
  return 0;
}

int Dump(DashboardModel& model, LogSource& log, int width, int height) {
  double now_s = 0;
  log.Poll(&model, &now_s);
  for (const auto& line : LayoutDashboard(model, now_s, width, height, log.name())) {
    std::printf("%s\n", line.text.c_str());
  }
  return 0;
}

}  // namespace

int RunDashboard(const DashboardRunOptions& o) {
  if (o.dump && o.log_path.empty()) {
    std::fprintf(stderr, "bdrl-dashboard: --dump needs --log\n");
    return 2;
  }
  DashboardModel model(o.model);
  try {
    if (!o.log_path.empty()) {
      LogSource log(o.log_path);
      return o.dump ? Dump(model, log, o.width, o.height) : RunScreen(model, log);
    }
    LiveSource live(o.lcm_url, &model);
    return RunScreen(model, live);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bdrl-dashboard: %s\n", e.what());
    return 1;
  }
}

}  // namespace bdrl::logger
