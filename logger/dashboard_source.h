// Where bdrl-dashboard's messages come from, with no LCM and no ncurses: a source feeds every
// message it has into a DashboardModel and keeps the model's clock. LogSource reads an LCM
// event log (one file, or the rotated set `<base>.00 ...`) and follows it as it grows; the
// live source over LCM is dashboard_run.cc's.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "logger/dashboard_model.h"
#include "logger/event_log.h"

namespace bdrl::logger {

class DashboardSource {
 public:
  virtual ~DashboardSource() = default;
  // Feeds every message not read yet into `model` and sets *now_s to the source's clock;
  // true if any came.
  virtual bool Poll(DashboardModel* model, double* now_s) = 0;
  // A descriptor that turns readable when messages wait; -1: none (the caller polls on a timer).
  virtual int fd() const { return -1; }
  // What the title names as the source ("log FILE", "live URL").
  virtual std::string name() const = 0;
};

class LogSource : public DashboardSource {
 public:
  // Throws std::runtime_error when neither `path` nor `path`.00 exists.
  explicit LogSource(const std::string& path);
  // The clock of a log is its timestamps: *now_s becomes the newest one read (never earlier
  // than it was). Stays on the last file, which may grow.
  bool Poll(DashboardModel* model, double* now_s) override;
  std::string name() const override { return "log " + path_; }

 private:
  std::string path_;
  std::vector<std::string> paths_;
  size_t next_ = 0;
  std::unique_ptr<EventLogReader> reader_;
};

}  // namespace bdrl::logger
