// The ncurses terminal of bdrl-dashboard, kept to this one file pair so that no other code
// sees ncurses' macros. Draws ScreenLines; keys are read without blocking.
#pragma once

#include <vector>

#include "logger/dashboard_layout.h"

namespace bdrl::logger {

// Keys the dashboard acts on; everything else is kOther.
enum class DashboardKey { kNone, kQuit, kNextRun, kResize, kOther };

class CursesScreen {
 public:
  CursesScreen();   // initscr, cbreak, noecho, non-blocking keys, hidden cursor
  ~CursesScreen();  // endwin
  CursesScreen(const CursesScreen&) = delete;
  CursesScreen& operator=(const CursesScreen&) = delete;

  int width() const;
  int height() const;
  // Replaces the screen with `lines` (clipped to the terminal).
  void Draw(const std::vector<ScreenLine>& lines);
  // The next pending key, kNone when there is none. KEY_RESIZE updates the size first.
  DashboardKey ReadKey();

 private:
  bool resized_ = false;  // the next Draw repaints the whole terminal
};

}  // namespace bdrl::logger
