// CSV metric files of a run folder, one row per message (header on the first line):
//   episodes.csv     one row per episode_summary_t (AGENT_EPISODE)
//   training.csv     one row per training_stats_t (AGENT_TRAIN and BAYES_TRAIN; `channel` column)
//   evaluation.csv   one row per evaluation_result_t (AGENT_EVAL)
//   uncertainty.csv  one row per Bayes-on training episode: its mean Eq. 8, 9, 11 uncertainties
// episodes.csv, evaluation.csv and uncertainty.csv end with the record columns `record`,
// `timeline` and `timeline_start` of the message (logger/record_ledger.h); new columns only ever
// go at the end, since scripts read these files by column position.
// An existing file is appended to (no second header), so a restarted logger keeps the rows.
#pragma once

#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "bdrl/episode_summary_t.hpp"
#include "bdrl/evaluation_result_t.hpp"
#include "bdrl/training_stats_t.hpp"

namespace bdrl::logger {

using CsvRow = std::vector<std::string>;

// One CSV file with a fixed header. Fields with a comma, quote or newline are quoted.
class CsvTable {
 public:
  // Opens `path` for appending. A last line cut off by a killed writer is removed first (its
  // record was never acknowledged, so it comes again). A file with another header (written by
  // an older version) is renamed to `<name>.legacy.csv` (or .legacy1.csv, ...) and a new file
  // started, so that no file mixes two layouts; legacy_path() then names it. Throws
  // std::runtime_error when the file cannot be opened.
  CsvTable(const std::string& path, std::vector<std::string> columns);
  ~CsvTable();
  CsvTable(const CsvTable&) = delete;
  CsvTable& operator=(const CsvTable&) = delete;

  // Throws std::invalid_argument when the row does not have one value per column.
  void AddRow(const std::vector<std::string>& values);
  void Flush();
  // The rows on disk, below the header (flushes first).
  std::vector<CsvRow> ReadRows();
  // Replaces the file atomically (a temporary file, then rename) by its header and the rows
  // for which `keep` is true; returns the others, in file order. Throws std::runtime_error when
  // the new file cannot be written (the old one is then unchanged).
  std::vector<CsvRow> Rewrite(const std::function<bool(const CsvRow&)>& keep);
  int64_t rows() const { return rows_; }  // rows added by this object
  const std::vector<std::string>& columns() const { return columns_; }
  const std::string& path() const { return path_; }
  const std::string& legacy_path() const { return legacy_path_; }
  bool truncated_line() const { return truncated_line_; }  // a cut-off last line was removed
  // The index of `column`, or -1.
  int ColumnIndex(const std::string& column) const;

 private:
  void Open();
  void WriteLine(const std::vector<std::string>& values);

  std::string path_, legacy_path_;
  std::FILE* file_ = nullptr;
  std::vector<std::string> columns_;
  int64_t rows_ = 0;
  bool truncated_line_ = false;
};

std::string CsvEscape(const std::string& field);
// The records of CSV text (RFC 4180 quoting; a line break inside quotes belongs to the field);
// a last record without its line break is included.
std::vector<CsvRow> ParseCsv(const std::string& text);

// The columns of episodes.csv and of evaluation.csv (their abandoned_*.csv files have the same).
std::vector<std::string> EpisodeColumns();
std::vector<std::string> EvaluationColumns();
std::vector<std::string> TrainingColumns();
// The row a message becomes.
CsvRow EpisodeRow(const episode_summary_t& episode);
CsvRow EvaluationRow(const evaluation_result_t& evaluation);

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
  CsvTable& episodes() { return episodes_; }
  CsvTable& evaluation() { return evaluation_; }
  CsvTable& uncertainty() { return uncertainty_; }
  CsvTable& training() { return training_; }

 private:
  CsvTable episodes_, training_, evaluation_, uncertainty_;
};

}  // namespace bdrl::logger
