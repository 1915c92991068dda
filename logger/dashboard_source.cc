#include "logger/dashboard_source.h"

#include <sys/stat.h>

#include <algorithm>
#include <stdexcept>

namespace bdrl::logger {

LogSource::LogSource(const std::string& path) : path_(path) {
  struct stat info {};
  paths_ = stat(path.c_str(), &info) == 0 ? std::vector<std::string>{path} : ListRotatedLogs(path);
  if (paths_.empty()) throw std::runtime_error("no log '" + path + "' (nor " + path + ".00)");
}

bool LogSource::Poll(DashboardModel* model, double* now_s) {
  bool any = false;
  while (true) {
    if (!reader_) reader_ = std::make_unique<EventLogReader>(paths_[next_++]);
    while (auto event = reader_->Next()) {
      *now_s = std::max(*now_s, static_cast<double>(event->timestamp_us) * 1e-6);
      model->Feed(event->channel, event->data.data(), event->data.size(), *now_s);
      any = true;
    }
    if (next_ >= paths_.size()) return any;  // stay on the last file: it may grow
    reader_.reset();
  }
}

}  // namespace bdrl::logger
