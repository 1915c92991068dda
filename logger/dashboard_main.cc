// bdrl-dashboard: the ncurses view of DashboardModel, on live LCM traffic or on a log file
// (--log reads it directly; a log still being written is followed as it grows). A thin shell
// around RunDashboard (dashboard_run.h).
#include <CLI/CLI.hpp>
#include <string>

#include "common/signals.h"
#include "logger/dashboard_run.h"

int main(int argc, char** argv) {
  CLI::App app{"bdrl-dashboard: service health and learning progress, live or from a log"};
  bdrl::logger::DashboardRunOptions o;
  app.add_option("--log", o.log_path, "read this LCM log (or the rotated set FILE.00, .01 ...)");
  app.add_option("--lcm-url", o.lcm_url, "LCM URL for live mode (default: $LCM_DEFAULT_URL)");
  app.add_option("--run-id", o.model.run_filter, "show only this run");
  app.add_option("--target-episodes", o.model.target_episodes, "episodes of the run, for ETA")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--window", o.model.moving_average_window, "moving-average window, episodes")
      ->check(CLI::Range(1, 100000));
  app.add_flag("--dump", o.dump, "print one screen of the log to stdout and exit (no ncurses)");
  app.add_option("--width", o.width, "--dump: columns")->check(CLI::Range(20, 1000));
  app.add_option("--height", o.height, "--dump: rows")->check(CLI::Range(5, 1000));
  CLI11_PARSE(app, argc, argv);
  bdrl::InstallStopHandlers();
  return bdrl::logger::RunDashboard(o);
}
