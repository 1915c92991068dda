// CSV metric files of a run folder, one row per message (header on the first line):
//   episodes.csv     one row per episode_summary_t (AGENT_EPISODE)
//   training.csv     one row per training_stats_t (AGENT_TRAIN and BAYES_TRAIN; `channel` column)
//   evaluation.csv   one row per evaluation_result_t (AGENT_EVAL)
//   uncertainty.csv  one row per Bayes-on training episode: its mean Eq. 8, 9, 11 uncertainties
// An existing file is appended to (no second header), so a restarted logger keeps the rows.
#pragma once

#include <cstdio>
#include <string>
#include <vector>

#include "bdrl/episode_summary_t.hpp"
#include "bdrl/evaluation_result_t.hpp"
#include "bdrl/training_stats_t.hpp"

namespace bdrl::logger {

// One CSV file with a fixed header. Fields with a comma, quote or newline are quoted.
class CsvTable {
 public:
  // Throws std::runtime_error when the file cannot be opened.
  CsvTable(const std::string& path, std::vector<std::string> columns);
  ~CsvTable();
  CsvTable(const CsvTable&) = delete;
  CsvTable& operator=(const CsvTable&) = delete;

  // Throws std::invalid_argument when the row does not have one value per column.
  void AddRow(const std::vector<std::string>& values);
  void Flush();
  int64_t rows() const { return rows_; }
  const std::vector<std::string>& columns() const { return columns_; }

 private:
  void WriteLine(const std::vector<std::string>& values);

  std::FILE* file_ = nullptr;
  std::vector<std::string> columns_;
  int64_t rows_ = 0;
};

std::string CsvEscape(const std::string& field);

// The four metric tables of one run folder.
class MetricsCsv {
 public:
  explicit MetricsCsv(const std::string& run_dir);

  void Add(const episode_summary_t& episode);
  void Add(const std::string& channel, const training_stats_t& stats);
  void Add(const evaluation_result_t& evaluation);
  void Flush();

  const CsvTable& episodes() const { return episodes_; }
  const CsvTable& training() const { return training_; }
  const CsvTable& evaluation() const { return evaluation_; }
  const CsvTable& uncertainty() const { return uncertainty_; }

 private:
  CsvTable episodes_, training_, evaluation_, uncertainty_;
};

}  // namespace bdrl::logger
