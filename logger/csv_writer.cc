#include "logger/csv_writer.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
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

// ---- CsvTable ----

CsvTable::CsvTable(const std::string& path, std::vector<std::string> columns)
    : columns_(std::move(columns)) {
  const bool fresh = FileSize(path) == 0;
  file_ = std::fopen(path.c_str(), "a");
  if (file_ == nullptr) {
    throw std::runtime_error("cannot open '" + path + "': " + std::strerror(errno));
  }
  if (fresh) WriteLine(columns_);
}

CsvTable::~CsvTable() {
  if (file_ != nullptr) std::fclose(file_);
}

void CsvTable::WriteLine(const std::vector<std::string>& values) {
  std::string line;
  for (size_t i = 0; i < values.size(); ++i) {
    if (i > 0) line += ',';
    line += CsvEscape(values[i]);
  }
  line += '\n';
  std::fwrite(line.data(), 1, line.size(), file_);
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

MetricsCsv::MetricsCsv(const std::string& run_dir)
    : episodes_(run_dir + "/episodes.csv", {"utime",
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
                                            "bayes_replaced_noise"}),
      training_(run_dir + "/training.csv", {"utime",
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
                                            "bayes_reference_u_model"}),
      evaluation_(run_dir + "/evaluation.csv",
                  {"utime", "run_id", "episode", "env_steps", "num_episodes", "success_rate",
                   "mean_return", "std_return"}),
      uncertainty_(run_dir + "/uncertainty.csv",
                   {"utime", "run_id", "episode", "env_id", "env_steps", "mean_u_model",
                    "mean_u_aleatoric", "mean_u_reward", "bayes_action_fraction"}) {}

void MetricsCsv::Add(const episode_summary_t& e) {
  episodes_.AddRow({Num(e.utime),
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
                    Num(e.bayes_replaced_noise)});
  if (e.bayes && !e.evaluation) {
    uncertainty_.AddRow({Num(e.utime), e.run_id, Num(e.episode), Num(e.env_id), Num(e.env_steps),
                         Num(e.mean_u_model), Num(e.mean_u_aleatoric), Num(e.mean_u_reward),
                         Num(e.bayes_action_fraction)});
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

void MetricsCsv::Add(const evaluation_result_t& r) {
  evaluation_.AddRow({Num(r.utime), r.run_id, Num(r.episode), Num(r.env_steps), Num(r.num_episodes),
                      Num(r.success_rate), Num(r.mean_return), Num(r.std_return)});
}

void MetricsCsv::Flush() {
  episodes_.Flush();
  training_.Flush();
  evaluation_.Flush();
  uncertainty_.Flush();
}

}  // namespace bdrl::logger
