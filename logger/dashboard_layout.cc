#include "logger/dashboard_layout.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>

namespace bdrl::logger {
namespace {

constexpr const char kLevels[] = " .:-=+*#%@";
constexpr int kNumLevels = sizeof(kLevels) - 1;
constexpr int kLabelWidth = 10;     // "u_model  |" before a sparkline
constexpr int kPlotLabelWidth = 9;  // "-12.345 |" before the plot
constexpr int kMinPlotRows = 5;
constexpr double kQuietS = 5.0;  // silence shown on the episode line from this long on

__attribute__((format(printf, 1, 2))) std::string Format(const char* format, ...) {
  char text[512];
  va_list args;
  va_start(args, format);
  std::vsnprintf(text, sizeof(text), format, args);
  va_end(args);
  return text;
}

// Bucket means when there are more values than columns, else the values themselves.
std::vector<double> Resample(const std::vector<double>& values, int width) {
  const size_t w = static_cast<size_t>(std::max(width, 1));
  if (values.size() <= w) return values;
  std::vector<double> out(w);
  for (size_t c = 0; c < w; ++c) {
    const size_t begin = c * values.size() / w, end = (c + 1) * values.size() / w;
    double sum = 0;
    for (size_t i = begin; i < end; ++i) sum += values[i];
    out[c] = sum / static_cast<double>(std::max<size_t>(end - begin, 1));
  }
  return out;
}

// hi - lo, or 0 when that is only rounding noise (a constant series is drawn flat).
double Span(double lo, double hi) {
  const double span = hi - lo;
  return span > 1e-9 * std::max(std::fabs(lo), std::fabs(hi)) ? span : 0.0;
}

const char* StateName(int8_t state) {
  switch (state) {
    case heartbeat_t::STATE_STARTING:
      return "start";
    case heartbeat_t::STATE_OK:
      return "ok";
    case heartbeat_t::STATE_WARN:
      return "WARN";
    case heartbeat_t::STATE_ERROR:
      return "ERROR";
    case heartbeat_t::STATE_STOPPED:
      return "stopped";
    default:
      return "?";
  }
}

// text cut to `width` characters with "~" in the middle, so that both ends stay readable.
std::string Fit(const std::string& text, int width) {
  if (width <= 0) return "";
  if (static_cast<int>(text.size()) <= width) return text;
  if (width < 5) return text.substr(0, static_cast<size_t>(width));
  const size_t head = static_cast<size_t>((width - 1) / 2);
  const size_t tail = static_cast<size_t>(width - 1) - head;
  return text.substr(0, head) + "~" + text.substr(text.size() - tail);
}

// A video's path from its run folder on ("<run>/videos/<file>"), else the file name.
std::string VideoName(const std::string& path, const std::string& run_id) {
  const size_t at = path.rfind("/" + run_id + "/");
  if (at != std::string::npos) return path.substr(at + 1);
  const size_t slash = path.rfind('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

std::string Percent(std::optional<double> fraction) {
  return fraction ? Format("%.0f%%", 100.0 * *fraction) : std::string("-");
}

void AddRunLines(const DashboardModel& model, const RunState& run, double now_s, int width,
                 std::vector<ScreenLine>* lines) {
  auto add = [lines](std::string text) { lines->push_back({std::move(text), LineStyle::kNormal}); };
  add(Format("task %s  algo %s  bayes %s  seed %lld", run.task.c_str(), run.algorithm.c_str(),
             run.bayes ? "on" : "off", static_cast<long long>(run.seed)));
  const auto eta = model.EtaSeconds(run, now_s);
  // A stall in the open: the clock goes on, and how long no episode has come.
  const auto silence = model.SilenceSeconds(run, now_s);
  const std::string quiet = silence && *silence >= kQuietS
                                ? "  no episode for " + FormatDuration(*silence)
                                : std::string();
  add(Format("episode %lld  env steps %lld  steps/s %.0f  elapsed %s  ETA %s%s",
             static_cast<long long>(run.episodes), static_cast<long long>(run.env_steps),
             model.EnvStepsPerSecond(run), FormatDuration(model.ElapsedSeconds(run, now_s)).c_str(),
             eta ? FormatDuration(*eta).c_str() : "-", quiet.c_str()));
  std::string eval = "eval -";
  if (run.last_eval) {
    eval = Format("eval %.0f%% ret %.1f @ep %lld", 100.0 * run.last_eval->success_rate,
                  run.last_eval->mean_return, static_cast<long long>(run.last_eval->episode));
  }
  add(Format("return %.2f  avg%d %.2f  success%d %s  %s",
             run.returns.empty() ? 0.0 : run.returns.back(), model.options().moving_average_window,
             model.SmoothedReturn(run), model.options().success_window,
             Percent(model.SuccessRate(run)).c_str(), eval.c_str()));
  add(Format("u_model %.3g  u_aleatoric %.3g  u_reward %.3g  bayes actions %s",
             TrailingMean(run.u_model, 1), TrailingMean(run.u_aleatoric, 1),
             TrailingMean(run.u_reward, 1),
             run.bayes_fraction.empty() ? "-" : Percent(run.bayes_fraction.back()).c_str()));
  std::string losses = "loss -";
  if (run.agent_train) {
    losses = Format("loss actor %.3g critic %.3g q %.3g", run.agent_train->actor_loss,
                    run.agent_train->critic_loss, run.agent_train->mean_q);
  }
  if (run.bayes_train) {
    // B_phi's losses: the action head's Gaussian NLL and the return head's cross-entropy.
    losses += Format(" | B_phi NLL %.3g CE %.3g", run.bayes_train->bayes_action_loss,
                     run.bayes_train->bayes_return_loss);
  }
  add(losses);
  if (run.last_video) {
    const std::string head =
        Format("video ep %lld: ", static_cast<long long>(run.last_video->episode));
    add(head +
        Fit(VideoName(run.last_video->path, run.run_id), width - static_cast<int>(head.size())));
  } else {
    add("video -");
  }
  const int spark_width = std::max(width - kLabelWidth, 1);
  add(Format("%-9s|", "return") + Sparkline(run.returns, spark_width));
  add(Format("%-9s|", "u_model") + Sparkline(run.u_model, spark_width));
  add(Format("%-9s|", "u_aleat") + Sparkline(run.u_aleatoric, spark_width));
  add(Format("%-9s|", "u_reward") + Sparkline(run.u_reward, spark_width));
}

void AddServiceLines(const std::vector<ServiceHealth>& services, int rows, int width,
                     std::vector<ScreenLine>* lines) {
  // INSTANCE takes what the other columns and 12 of MESSAGE leave, 18 to 40 characters.
  constexpr int kOtherColumns = 16 + 1 + 1 + 7 + 1 + 7 + 1 + 6 + 1 + 5 + 1;
  const int inst = std::clamp(width - kOtherColumns - 12, 18, 40);
  lines->push_back({Format("%-16s %-*s %-7s %7s %6s %5s %s", "SERVICE", inst, "INSTANCE", "STATE",
                           "RATE/s", "SEEN", "ERR", "MESSAGE"),
                    LineStyle::kHeader});
  const int shown = static_cast<int>(services.size()) > rows ? rows - 1 : rows;
  for (int i = 0; i < static_cast<int>(services.size()) && i < shown; ++i) {
    const ServiceHealth& s = services[static_cast<size_t>(i)];
    std::string note = s.message;
    if (!s.nonzero_errors.empty()) {
      note.clear();
      for (const auto& [name, value] : s.nonzero_errors) {
        note += Format("%s=%lld ", name.c_str(), static_cast<long long>(value));
      }
    }
    // A replaced process (another pid on the row) comes first: what it lost may matter.
    if (s.restarts > 0) {
      note = Format("restarts=%lld ", static_cast<long long>(s.restarts)) + note;
    }
    LineStyle style = LineStyle::kNormal;
    if (s.state == heartbeat_t::STATE_ERROR || s.state == heartbeat_t::STATE_WARN) {
      style = LineStyle::kError;
    }
    if (s.stale) style = LineStyle::kStale;
    lines->push_back({Format("%-16.16s %-*s %-7s %7.1f %5.1fs %5lld %s", s.service.c_str(), inst,
                             Fit(s.instance, inst).c_str(), s.stale ? "STALE" : StateName(s.state),
                             s.rate_hz, s.age_s, static_cast<long long>(s.errors), note.c_str()),
                      style});
  }
  if (shown < static_cast<int>(services.size())) {
    lines->push_back({Format("... %d more services", static_cast<int>(services.size()) - shown),
                      LineStyle::kNormal});
  }
}

}  // namespace

std::string FormatDuration(double seconds) {
  if (seconds < 0 || !std::isfinite(seconds)) return "";
  const auto total = static_cast<long long>(seconds);
  return Format("%lld:%02lld:%02lld", total / 3600, total / 60 % 60, total % 60);
}

std::string Sparkline(const std::vector<double>& values, int width) {
  const std::vector<double> points = Resample(values, width);
  if (points.empty()) return "";
  const auto [lo, hi] = std::minmax_element(points.begin(), points.end());
  const double span = Span(*lo, *hi);
  std::string line;
  for (double v : points) {
    const double t = span > 0 ? (v - *lo) / span : 0.5;
    line +=
        kLevels[std::clamp(static_cast<int>(std::lround(t * (kNumLevels - 1))), 0, kNumLevels - 1)];
  }
  return line;
}

std::vector<std::string> AsciiPlot(const std::vector<double>& values, int width, int height,
                                   const std::vector<std::pair<int64_t, double>>& marks,
                                   int64_t episodes) {
  const int plot_width = std::max(width - kPlotLabelWidth, 1);
  const std::vector<double> points = Resample(values, plot_width);
  std::vector<std::string> grid(static_cast<size_t>(std::max(height, 1)),
                                std::string(static_cast<size_t>(plot_width), ' '));
  double lo = 0, hi = 0;
  if (!points.empty()) {
    lo = *std::min_element(points.begin(), points.end());
    hi = *std::max_element(points.begin(), points.end());
  }
  // The marks share the scale, and stand at their episode's column.
  for (const auto& [episode, value] : marks) {
    if (!std::isfinite(value)) continue;
    if (points.empty()) lo = hi = value;
    lo = std::min(lo, value);
    hi = std::max(hi, value);
  }
  const int rows = static_cast<int>(grid.size());
  const auto row_of = [&](double v) {
    const double t = Span(lo, hi) > 0 ? (hi - v) / (hi - lo) : 0.5;
    return std::clamp(static_cast<int>(std::lround(t * (rows - 1))), 0, rows - 1);
  };
  for (size_t c = 0; c < points.size(); ++c) grid[static_cast<size_t>(row_of(points[c]))][c] = '*';
  const int columns = points.empty() ? plot_width : static_cast<int>(points.size());
  for (const auto& [episode, value] : marks) {
    if (!std::isfinite(value)) continue;
    const int64_t span = std::max<int64_t>(episodes, 1);
    const int c = std::clamp(static_cast<int>(episode * columns / span) - 1, 0, columns - 1);
    grid[static_cast<size_t>(row_of(value))][static_cast<size_t>(c)] = 'o';
  }
  std::vector<std::string> out;
  for (int r = 0; r < rows; ++r) {
    std::string label;
    if (r == 0) label = Format("%8.3g", hi);
    if (r == rows - 1) label = Format("%8.3g", lo);
    out.push_back(Format("%8s|", label.c_str()) + grid[static_cast<size_t>(r)]);
  }
  return out;
}

std::vector<ScreenLine> LayoutDashboard(const DashboardModel& model, double now_s, int width,
                                        int height, const std::string& source) {
  std::vector<ScreenLine> lines;
  const RunState* run = model.current_run();
  const auto& runs = model.run_ids();
  // The key hint always; the run id and the source cut in the middle to what the width leaves
  // (the run id is on the plot's title too).
  const std::string head =
      Format("BDRL dashboard  run %d/%zu ", model.current_run_index() + 1, runs.size());
  const std::string hint = "  q quit, r/Tab run";
  const std::string run_id = run ? run->run_id : "(none yet)";
  const int room = width - static_cast<int>(head.size() + hint.size());
  const int run_width = std::min(static_cast<int>(run_id.size()), std::max(room - 16, 12));
  const int source_width = room - run_width - 4;  // "  [" and "]"
  lines.push_back({head + Fit(run_id, run_width) + hint +
                       (source_width >= 8 ? "  [" + Fit(source, source_width) + "]" : ""),
                   LineStyle::kTitle});
  if (run != nullptr) {
    AddRunLines(model, *run, now_s, width, &lines);
  } else {
    lines.push_back({"waiting for AGENT_EPISODE, HEARTBEAT ...", LineStyle::kNormal});
  }
  const std::vector<ServiceHealth> services = model.Services(now_s);
  const int fixed = static_cast<int>(lines.size()) + 1;  // + service table header
  const int plot_rows = height - fixed - static_cast<int>(services.size()) - 2;
  if (run != nullptr && plot_rows >= kMinPlotRows) {
    const std::string what =
        Format(": return, moving average of %d (*), evaluations (o), %zu episodes",
               model.options().moving_average_window, run->returns.size());
    lines.push_back(
        {Fit(run->run_id, width - static_cast<int>(what.size())) + what, LineStyle::kHeader});
    for (auto& row :
         AsciiPlot(MovingAverage(run->returns, model.options().moving_average_window), width,
                   plot_rows, run->evals, static_cast<int64_t>(run->returns.size()))) {
      lines.push_back({std::move(row), LineStyle::kNormal});
    }
  }
  AddServiceLines(services, std::max(height - static_cast<int>(lines.size()) - 1, 1), width,
                  &lines);
  if (static_cast<int>(lines.size()) > height)
    lines.resize(static_cast<size_t>(std::max(height, 0)));
  for (auto& line : lines) {
    if (static_cast<int>(line.text.size()) > width) line.text.resize(static_cast<size_t>(width));
  }
  return lines;
}

}  // namespace bdrl::logger
