// The dashboard screen as text lines, with no ncurses: the ncurses view only prints them.
// Fits 80x24; on a bigger terminal the return curve becomes an ASCII plot as tall as the room
// left and the sparklines grow with the width.
//
// Screen, top to bottom:
//   title (run k/n, keys) | run: task, algorithm, bayes, seed | progress: episode, env steps,
//   steps/s, elapsed, ETA | return: last, moving average, success(100), last eval |
//   uncertainties (Eq. 8, 9, 11) | losses | video | sparklines (return, u_model, ...) |
//   [plot of the smoothed return] | service table (one row per service).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "logger/dashboard_model.h"

namespace bdrl::logger {

enum class LineStyle { kNormal, kTitle, kHeader, kStale, kError };

struct ScreenLine {
  std::string text;
  LineStyle style = LineStyle::kNormal;
};

// `source` names where the data comes from ("live udpm://...", "log FILE").
std::vector<ScreenLine> LayoutDashboard(const DashboardModel& model, double now_s, int width,
                                        int height, const std::string& source);

// `values` squeezed (bucket means) or stretched into `width` ASCII levels " .:-=+*#%@",
// scaled between their min and max.
std::string Sparkline(const std::vector<double>& values, int width);
// A `height` x `width` plot with a y-axis label column (part of `width`): `values` as '*', and
// `marks` (x in [0, episodes], y on the same scale) as 'o' (the evaluations' returns).
std::vector<std::string> AsciiPlot(const std::vector<double>& values, int width, int height,
                                   const std::vector<std::pair<int64_t, double>>& marks = {},
                                   int64_t episodes = 0);
// "1:02:03" (h:mm:ss); "" for a negative value.
std::string FormatDuration(double seconds);

}  // namespace bdrl::logger
