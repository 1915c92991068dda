// bdrl-dashboard's run: a DashboardModel fed by a log (LogSource) or by live LCM traffic, shown
// on the terminal with ncurses (CursesScreen) until q or a stop signal, or printed once as
// text (--dump).
#pragma once

#include <string>

#include "logger/dashboard_model.h"

namespace bdrl::logger {

struct DashboardRunOptions {
  DashboardOptions model;
  std::string log_path;         // "" = live traffic on lcm_url
  std::string lcm_url;          // "" = the environment's LCM_DEFAULT_URL
  bool dump = false;            // print one screen of the log to stdout and return (needs log_path)
  int width = 80, height = 24;  // the size of the --dump screen
};

// The process's exit code: 0 after q or a stop signal (or the dump), 1 when the log cannot be
// read or LCM cannot start, 2 for --dump without a log.
int RunDashboard(const DashboardRunOptions& options);

}  // namespace bdrl::logger
