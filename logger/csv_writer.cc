#include "logger/csv_writer.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace bdrl::logger {
namespace {

std::string Num(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.9g", value);
  return text;
}
std::string Num(int64_t value) { return std::to_string(value); }
std::string Num(int32_t value) { return std::to_string(value); }
std::string Bool(bool value) { return value ? "1" : "0"; }

int64_t FileSize(const std::string& path) {
  struct stat info {};
  return stat(path.c_str(), &info) == 0 ? static_cast<int64_t>(info.st_size) : 0;
}

bool Exists(const std::string& path) {
  struct stat info {};
  return stat(path.c_str(), &info) == 0;
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string JoinLine(const std::vector<std::string>& values) {
  std::string line;
  for (size_t i = 0; i < values.size(); ++i) {
    if (i > 0) line += ',';
    line += CsvEscape(values[i]);
  }
  return line + '\n';
}

// `<dir>/<name>.legacy.csv`, or .legacy1.csv, ... when taken.
std::string LegacyPath(const std::string& path) {
  const std::string stem = path.size() > 4 && path.compare(path.size() - 4, 4, ".csv") == 0
                               ? path.substr(0, path.size() - 4)
                               : path;
  std::string candidate = stem + ".legacy.csv";
  for (int i = 1; Exists(candidate); ++i) candidate = stem + ".legacy" + std::to_string(i) + ".csv";
  return candidate;
}

// The record columns every numbered table ends with (logger/record_ledger.h).
void AppendRecordColumns(std::vector<std::string>* columns) {
  columns->insert(columns->end(), {"record", "timeline", "timeline_start"});
}

}  // namespace

std::string CsvEscape(const std::string& field) {
  if (field.find_first_of(",\"\n\r") == std::string::npos) return field;
  std::string quoted = "\"";
  for (char c : field) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + "\"";
}

std::vector<CsvRow> ParseCsv(const std::string& text) {
  std::vector<CsvRow> rows;
  CsvRow row;
  std::string field;
  bool quoted = false, any = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    any = true;
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        field += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      row.push_back(std::move(field));
      field.clear();
    } else if (c == '\n') {
      if (!field.empty() && field.back() == '\r') field.pop_back();
      row.push_back(std::move(field));
      field.clear();
      rows.push_back(std::move(row));
      row.clear();
      any = false;
    } else {
      field += c;
    }
  }
  if (any) {
    row.push_back(std::move(field));
    rows.push_back(std::move(row));
  }
  return rows;
}

// ---- CsvTable ----

CsvTable::CsvTable(const std::string& path, std::vector<std::string> columns)
    : path_(path), columns_(std::move(columns)) {
  if (FileSize(path_) > 0) {
    std::string text = ReadAll(path_);
    const size_t header_end = text.find('\n');
    const std::vector<CsvRow> header = ParseCsv(text.substr(0, header_end));
    if (header.empty() || header[0] != columns_) {
      legacy_path_ = LegacyPath(path_);
      if (std::rename(path_.c_str(), legacy_path_.c_str()) != 0) {
        throw std::runtime_error("cannot rename '" + path_ + "': " + std::strerror(errno));
      }
    } else if (text.back() != '\n') {
      // A killed writer's last line: keep everything up to the last whole line.
      const size_t keep = text.find_last_of('\n') + 1;  // 0 when only a partial header
      if (truncate(path_.c_str(), static_cast<off_t>(keep)) != 0) {
        throw std::runtime_error("cannot truncate '" + path_ + "': " + std::strerror(errno));
      }
      truncated_line_ = true;
    }
  }
  Open();
}

CsvTable::~CsvTable() {
  if (file_ != nullptr) std::fclose(file_);
}

void CsvTable::Open() {
  const bool fresh = FileSize(path_) == 0;
  file_ = std::fopen(path_.c_str(), "a");
  if (file_ == nullptr) {
    throw std::runtime_error("cannot open '" + path_ + "': " + std::strerror(errno));
  }
  if (fresh) WriteLine(columns_);
}

void CsvTable::WriteLine(const std::vector<std::string>& values) {
  const std::string line = JoinLine(values);
  std::fwrite(line.data(), 1, line.size(), file_);
}

int CsvTable::ColumnIndex(const std::string& column) const {
  for (size_t i = 0; i < columns_.size(); ++i) {
    if (columns_[i] == column) return static_cast<int>(i);
  }
  return -1;
}

std::vector<CsvRow> CsvTable::ReadRows() {
  Flush();
  std::vector<CsvRow> rows = ParseCsv(ReadAll(path_));
  if (!rows.empty()) rows.erase(rows.begin());  // the header
  return rows;
}

std::vector<CsvRow> CsvTable::Rewrite(const std::function<bool(const CsvRow&)>& keep) {
  std::vector<CsvRow> removed;
  std::string text = JoinLine(columns_);
  for (CsvRow& row : ReadRows()) {
    if (keep(row)) {
      text += JoinLine(row);
    } else {
      removed.push_back(std::move(row));
    }
  }
  if (removed.empty()) return removed;
  const std::string temp = path_ + ".tmp";
  std::FILE* out = std::fopen(temp.c_str(), "w");
  const bool written = out != nullptr &&
                       std::fwrite(text.data(), 1, text.size(), out) == text.size() &&
                       std::fflush(out) == 0 && fsync(fileno(out)) == 0;
  if (out != nullptr) std::fclose(out);
  if (!written || std::rename(temp.c_str(), path_.c_str()) != 0) {
    std::remove(temp.c_str());
    throw std::runtime_error("cannot rewrite '" + path_ + "': " + std::strerror(errno));
  }
  std::fclose(file_);
  file_ = nullptr;
  Open();
  return removed;
}

void CsvTable::AddRow(const std::vector<std::string>& values) {
  if (values.size() != columns_.size()) {
    throw std::invalid_argument("CSV row has " + std::to_string(values.size()) + " values for " +
                                std::to_string(columns_.size()) + " columns");
  }
  WriteLine(values);
  ++rows_;
}

void CsvTable::Flush() { std::fflush(file_); }

// ---- MetricsCsv ----

std::vector<std::string> EpisodeColumns() {
  std::vector<std::string> columns{"utime",
                                   "run_id",
                                   "task",
                                   "algorithm",
                                   "bayes",
                                   "seed",
                                   "episode",
                                   "env_id",
                                   "evaluation",
                                   "episode_return",
                                   "success",
                                   "length",
                                   "env_steps",
                                   "wall_time_s",
                                   "mean_u_model",
                                   "mean_u_aleatoric",
                                   "mean_u_reward",
                                   "bayes_action_fraction",
                                   "grasped_start",
                                   "bayes_q_gap",
                                   "bayes_rank_corr",
                                   "bayes_replaced_random",
                                   "bayes_replaced_noise"};
  AppendRecordColumns(&columns);
  return columns;
}

std::vector<std::string> EvaluationColumns() {
  std::vector<std::string> columns{"utime",        "run_id",       "episode",     "env_steps",
                                   "num_episodes", "success_rate", "mean_return", "std_return"};
  AppendRecordColumns(&columns);
  return columns;
}

namespace {
std::vector<std::string> UncertaintyColumns() {
  std::vector<std::string> columns{"utime",
                                   "run_id",
                                   "episode",
                                   "env_id",
                                   "env_steps",
                                   "mean_u_model",
                                   "mean_u_aleatoric",
                                   "mean_u_reward",
                                   "bayes_action_fraction"};
  AppendRecordColumns(&columns);
  return columns;
}
}  // namespace

CsvRow EpisodeRow(const episode_summary_t& e) {
  return {Num(e.utime),
          e.run_id,
          e.task,
          e.algorithm,
          Bool(e.bayes),
          Num(e.seed),
          Num(e.episode),
          Num(e.env_id),
          Bool(e.evaluation),
          Num(e.episode_return),
          Bool(e.success),
          Num(e.length),
          Num(e.env_steps),
          Num(e.wall_time_s),
          Num(e.mean_u_model),
          Num(e.mean_u_aleatoric),
          Num(e.mean_u_reward),
          Num(e.bayes_action_fraction),
          Bool(e.grasped_start),
          Num(e.bayes_q_gap),
          Num(e.bayes_rank_corr),
          Num(e.bayes_replaced_random),
          Num(e.bayes_replaced_noise),
          Num(e.record),
          Num(e.timeline),
          Num(e.timeline_start)};
}

CsvRow EvaluationRow(const evaluation_result_t& r) {
  return {Num(r.utime),         r.run_id,
          Num(r.episode),       Num(r.env_steps),
          Num(r.num_episodes),  Num(r.success_rate),
          Num(r.mean_return),   Num(r.std_return),
          Num(r.record),        Num(r.timeline),
          Num(r.timeline_start)};
}

std::vector<std::string> TrainingColumns() {
  return {"utime",
          "run_id",
          "channel",
          "source",
          "algorithm",
          "episode",
          "env_steps",
          "updates",
          "actor_loss",
          "critic_loss",
          "mean_q",
          "alpha",
          "entropy",
          "updates_per_s",
          "env_steps_per_s",
          "bayes_action_loss",
          "bayes_return_loss",
          "acceptance_rate",
          "degraded_steps",
          "bayes_reference_u_model"};
}

MetricsCsv::MetricsCsv(const std::string& run_dir)
    : episodes_(run_dir + "/episodes.csv", EpisodeColumns()),
      training_(run_dir + "/training.csv", TrainingColumns()),
      evaluation_(run_dir + "/evaluation.csv", EvaluationColumns()),
      uncertainty_(run_dir + "/uncertainty.csv", UncertaintyColumns()) {}

void MetricsCsv::Add(const episode_summary_t& e) {
  episodes_.AddRow(EpisodeRow(e));
  if (e.bayes && !e.evaluation) {
    uncertainty_.AddRow({Num(e.utime), e.run_id, Num(e.episode), Num(e.env_id), Num(e.env_steps),
                         Num(e.mean_u_model), Num(e.mean_u_aleatoric), Num(e.mean_u_reward),
                         Num(e.bayes_action_fraction), Num(e.record), Num(e.timeline),
                         Num(e.timeline_start)});
  }
}

void MetricsCsv::Add(const std::string& channel, const training_stats_t& s) {
  training_.AddRow({Num(s.utime),
                    s.run_id,
                    channel,
                    s.source,
                    s.algorithm,
                    Num(s.episode),
                    Num(s.env_steps),
                    Num(s.updates),
                    Num(s.actor_loss),
                    Num(s.critic_loss),
                    Num(s.mean_q),
                    Num(s.alpha),
                    Num(s.entropy),
                    Num(s.updates_per_s),
                    Num(s.env_steps_per_s),
                    Num(s.bayes_action_loss),
                    Num(s.bayes_return_loss),
                    Num(s.acceptance_rate),
                    Num(s.degraded_steps),
                    Num(s.bayes_reference_u_model)});
}

void MetricsCsv::Add(const evaluation_result_t& r) { evaluation_.AddRow(EvaluationRow(r)); }

void MetricsCsv::Flush() {
  episodes_.Flush();
  training_.Flush();
  evaluation_.Flush();
  uncertainty_.Flush();
}

}  // namespace bdrl::logger
