// The review of a run's videos: videos/index.csv read and checked row by row (LoadVideoIndex),
// a selection of its rows (sort, filters, limit: SelectRows) and the table bdrl-review prints
// (FormatTable). No LCM, no FFmpeg.
#pragma once

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "render_service/video_index.h"

namespace bdrl::review {

using sim::VideoIndexRow;

// A row or column of index.csv that cannot be used; what() names the line and column.
class IndexError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct VideoIndexTable {
  std::filesystem::path csv;          // the index file read
  std::filesystem::path videos_dir;   // where its `file` column points
  std::vector<VideoIndexRow> rows;    // in file order
  std::vector<std::string> warnings;  // what was skipped (an unfinished last line)
};

// <run>/videos/index.csv (or <dir>/index.csv when `dir` is a videos folder). Every row must
// have all the header's fields, numbers that parse, kind = train/eval matching `evaluation`,
// success 0/1, frames >= 1, and a file in the videos folder that exists and is indexed once.
// A last line without its newline (a write cut off by a crash) is skipped with a warning.
// @throws IndexError naming the line and column of the first problem.
VideoIndexTable LoadVideoIndex(const std::filesystem::path& dir);

enum class SortKey {
  kFile,        // file order
  kFailures,    // failures first, then lowest return
  kUModel,      // highest mean U_model first
  kUAleatoric,  // highest mean U_aleatoric first
  kUReward,     // highest mean U_reward first
  kLastEval,    // the last evaluation's episodes first, then earlier ones, training last
};

// "file", "failures", "uncertainty" (= "u_model"), "u_aleatoric", "u_reward", "last-eval".
// @throws std::invalid_argument naming the accepted keys.
SortKey ParseSortKey(const std::string& text);

struct Selection {
  SortKey sort = SortKey::kFile;
  std::optional<std::string> kind;  // "train" or "eval"
  std::optional<bool> success;
  int limit = 0;  // 0: all
};

// Adds one "--filter" term: kind=train|eval or success=0|1.
// @throws std::invalid_argument for anything else.
void AddFilter(const std::string& term, Selection* selection);

// The rows kept by the filters, sorted (ties keep file order), at most `limit` of them.
std::vector<VideoIndexRow> SelectRows(const std::vector<VideoIndexRow>& rows,
                                      const Selection& selection);

// "train" or "eval".
std::string KindOf(const VideoIndexRow& row);

// An aligned text table, one line per row after the header, numbered from 1.
std::string FormatTable(const std::vector<VideoIndexRow>& rows);

}  // namespace bdrl::review
