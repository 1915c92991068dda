#include "logger/curses_screen.h"

#include <ncurses.h>

namespace bdrl::logger {
namespace {

attr_t AttributeOf(LineStyle style) {
  switch (style) {
    case LineStyle::kTitle:
      return A_REVERSE;
    case LineStyle::kHeader:
      return A_BOLD;
    case LineStyle::kStale:
      return A_DIM;
    case LineStyle::kError:
      return A_BOLD;
    default:
      return A_NORMAL;
  }
}

}  // namespace

CursesScreen::CursesScreen() {
  initscr();
  cbreak();
  noecho();
  keypad(stdscr, TRUE);
  nodelay(stdscr, TRUE);
  curs_set(0);
}

CursesScreen::~CursesScreen() { endwin(); }

int CursesScreen::width() const { return getmaxx(stdscr); }
int CursesScreen::height() const { return getmaxy(stdscr); }

void CursesScreen::Draw(const std::vector<ScreenLine>& lines) {
  // After a resize the terminal's contents are not what ncurses remembers: repaint it all.
  if (resized_) {
    clear();
    resized_ = false;
  } else {
    erase();
  }
  const int rows = height(), cols = width();
  for (int row = 0; row < rows && row < static_cast<int>(lines.size()); ++row) {
    const ScreenLine& line = lines[static_cast<size_t>(row)];
    const attr_t attribute = AttributeOf(line.style);
    attron(attribute);
    mvaddnstr(row, 0, line.text.c_str(), cols);
    attroff(attribute);
  }
  refresh();
}

DashboardKey CursesScreen::ReadKey() {
  const int key = getch();
  switch (key) {
    case ERR:
      return DashboardKey::kNone;
    case 'q':
    case 'Q':
      return DashboardKey::kQuit;
    case 'r':
    case 'R':
    case '\t':
      return DashboardKey::kNextRun;
    case KEY_RESIZE:  // ncurses has updated LINES and COLS
      resized_ = true;
      return DashboardKey::kResize;
    default:
      return DashboardKey::kOther;
  }
}

}  // namespace bdrl::logger
