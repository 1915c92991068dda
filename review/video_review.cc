#include "review/video_review.h"

#include <algorithm>
#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace bdrl::review {

namespace fs = std::filesystem;

namespace {

std::vector<std::string> SplitFields(const std::string& line) {
  std::vector<std::string> fields;
  size_t start = 0;
  for (;;) {
    const size_t comma = line.find(',', start);
    fields.push_back(line.substr(start, comma - start));
    if (comma == std::string::npos) return fields;
    start = comma + 1;
  }
}

// Reads one row's fields by column name and says which line and column a bad value is in.
class RowReader {
 public:
  RowReader(const fs::path& csv, int line, const std::map<std::string, size_t>& columns,
            const std::vector<std::string>& fields)
      : csv_(csv), line_(line), columns_(columns), fields_(fields) {}

  [[noreturn]] void Fail(const std::string& column, const std::string& why) const {
    throw IndexError(csv_.string() + " line " + std::to_string(line_) + ", column " + column +
                     ": " + why);
  }

  const std::string& Text(const std::string& column) const { return fields_[columns_.at(column)]; }

  int64_t Integer(const std::string& column, int64_t min, int64_t max) const {
    const std::string& text = Text(column);
    errno = 0;
    char* end = nullptr;
    const long long v = std::strtoll(text.c_str(), &end, 10);
    if (text.empty() || end != text.c_str() + text.size() || errno != 0) {
      Fail(column, "'" + text + "' is not an integer");
    }
    if (v < min || v > max) {
      Fail(column,
           text + " is out of range [" + std::to_string(min) + ", " + std::to_string(max) + "]");
    }
    return v;
  }

  double Number(const std::string& column) const {
    const std::string& text = Text(column);
    errno = 0;
    char* end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v)) {
      Fail(column, "'" + text + "' is not a finite number");
    }
    return v;
  }

 private:
  const fs::path& csv_;
  int line_;
  const std::map<std::string, size_t>& columns_;
  const std::vector<std::string>& fields_;
};

std::vector<std::string> HeaderColumns() { return SplitFields(sim::kVideoIndexHeader); }

}  // namespace

VideoIndexTable LoadVideoIndex(const fs::path& dir) {
  VideoIndexTable table;
  if (fs::exists(dir / "videos" / "index.csv")) {
    table.videos_dir = dir / "videos";
  } else if (fs::exists(dir / "index.csv")) {
    table.videos_dir = dir;
  } else {
    throw IndexError("no videos/index.csv in " + dir.string() +
                     " (a run folder whose run recorded videos is needed)");
  }
  table.csv = table.videos_dir / "index.csv";
  std::ifstream in(table.csv, std::ios::binary);
  if (!in) throw IndexError("cannot read " + table.csv.string());
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());

  std::vector<std::string> lines;
  size_t start = 0;
  while (start < text.size()) {
    const size_t end = text.find('\n', start);
    if (end == std::string::npos) {
      table.warnings.push_back(table.csv.string() + " line " + std::to_string(lines.size() + 1) +
                               ": no newline at its end (a write cut off), skipped");
      break;
    }
    std::string line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
    start = end + 1;
  }
  if (lines.empty()) throw IndexError(table.csv.string() + ": empty, not even a header");

  const std::vector<std::string> header = SplitFields(lines[0]);
  std::map<std::string, size_t> columns;
  for (size_t i = 0; i < header.size(); ++i) {
    if (!columns.emplace(header[i], i).second) {
      throw IndexError(table.csv.string() + " line 1: column " + header[i] + " appears twice");
    }
  }
  for (const std::string& need : HeaderColumns()) {
    if (columns.count(need) == 0) {
      throw IndexError(table.csv.string() + " line 1: the header has no column " + need +
                       " (expected " + sim::kVideoIndexHeader + ")");
    }
  }

  std::set<std::string> seen;
  for (size_t i = 1; i < lines.size(); ++i) {
    const int line = static_cast<int>(i) + 1;
    if (lines[i].empty()) continue;
    const std::vector<std::string> fields = SplitFields(lines[i]);
    if (fields.size() != header.size()) {
      throw IndexError(table.csv.string() + " line " + std::to_string(line) + ": " +
                       std::to_string(fields.size()) + " fields, the header has " +
                       std::to_string(header.size()));
    }
    const RowReader r(table.csv, line, columns, fields);
    VideoIndexRow row;
    row.file = r.Text("file");
    if (row.file.empty() || row.file.find('/') != std::string::npos || row.file == "." ||
        row.file == "..") {
      r.Fail("file", "'" + row.file + "' is not a file name inside videos/");
    }
    if (!seen.insert(row.file).second) r.Fail("file", row.file + " is indexed twice");
    const fs::path video = table.videos_dir / row.file;
    if (!fs::is_regular_file(video)) r.Fail("file", video.string() + " does not exist");
    row.id.episode = r.Integer("episode", 0, INT64_MAX);
    row.id.evaluation = static_cast<int32_t>(r.Integer("evaluation", 0, INT32_MAX));
    row.id.eval_episode = static_cast<int32_t>(r.Integer("eval_episode", 0, INT32_MAX));
    row.id.env_id = static_cast<int32_t>(r.Integer("env", 0, INT32_MAX));
    const std::string& kind = r.Text("kind");
    if (kind != "train" && kind != "eval") r.Fail("kind", "'" + kind + "' is not train or eval");
    if ((kind == "eval") != (row.id.evaluation >= 1)) {
      r.Fail("kind", kind + " does not match evaluation " + std::to_string(row.id.evaluation) +
                         " (0 is training)");
    }
    row.success = r.Integer("success", 0, 1) == 1;
    row.episode_return = r.Number("return");
    row.frames = static_cast<int>(r.Integer("frames", 1, INT32_MAX));
    row.mean_u_model = r.Number("mean_u_model");
    row.mean_u_aleatoric = r.Number("mean_u_aleatoric");
    row.mean_u_reward = r.Number("mean_u_reward");
    row.bayes_share = r.Number("bayes_share");
    table.rows.push_back(row);
  }
  return table;
}

SortKey ParseSortKey(const std::string& text) {
  if (text == "file") return SortKey::kFile;
  if (text == "failures") return SortKey::kFailures;
  if (text == "uncertainty" || text == "u_model") return SortKey::kUModel;
  if (text == "u_aleatoric") return SortKey::kUAleatoric;
  if (text == "u_reward") return SortKey::kUReward;
  if (text == "last-eval") return SortKey::kLastEval;
  throw std::invalid_argument("--sort " + text +
                              ": use file, failures, uncertainty (u_model), u_aleatoric, "
                              "u_reward or last-eval");
}

void AddFilter(const std::string& term, Selection* selection) {
  if (term == "kind=train" || term == "kind=eval") {
    selection->kind = term.substr(5);
  } else if (term == "success=0" || term == "success=1") {
    selection->success = term.back() == '1';
  } else {
    throw std::invalid_argument("--filter " + term +
                                ": use kind=train, kind=eval, success=0 or success=1");
  }
}

std::string KindOf(const VideoIndexRow& row) { return row.id.evaluation == 0 ? "train" : "eval"; }

std::vector<VideoIndexRow> SelectRows(const std::vector<VideoIndexRow>& rows,
                                      const Selection& selection) {
  std::vector<VideoIndexRow> kept;
  for (const VideoIndexRow& row : rows) {
    if (selection.kind && KindOf(row) != *selection.kind) continue;
    if (selection.success && row.success != *selection.success) continue;
    kept.push_back(row);
  }
  const auto by = [&](auto less) { std::stable_sort(kept.begin(), kept.end(), less); };
  using Row = VideoIndexRow;
  switch (selection.sort) {
    case SortKey::kFile:
      break;
    case SortKey::kFailures:
      by([](const Row& a, const Row& b) {
        if (a.success != b.success) return !a.success;
        return a.episode_return < b.episode_return;
      });
      break;
    case SortKey::kUModel:
      by([](const Row& a, const Row& b) { return a.mean_u_model > b.mean_u_model; });
      break;
    case SortKey::kUAleatoric:
      by([](const Row& a, const Row& b) { return a.mean_u_aleatoric > b.mean_u_aleatoric; });
      break;
    case SortKey::kUReward:
      by([](const Row& a, const Row& b) { return a.mean_u_reward > b.mean_u_reward; });
      break;
    case SortKey::kLastEval:
      // Evaluation numbers grow through a run, and training rows have 0, so they come last.
      by([](const Row& a, const Row& b) { return a.id.evaluation > b.id.evaluation; });
      break;
  }
  if (selection.limit > 0 && kept.size() > static_cast<size_t>(selection.limit)) {
    kept.resize(static_cast<size_t>(selection.limit));
  }
  return kept;
}

std::string FormatTable(const std::vector<VideoIndexRow>& rows) {
  const std::vector<std::string> header = {"#",       "file",    "kind",     "episode", "eval",
                                           "eval_ep", "env",     "success",  "return",  "frames",
                                           "U_model", "U_aleat", "U_reward", "bayes"};
  std::vector<std::vector<std::string>> cells;
  cells.push_back(header);
  // Two decimals for returns and shares, four significant digits for uncertainties.
  const auto fixed2 = [](double v) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%.2f", v);
    return std::string(buf);
  };
  const auto sig4 = [](double v) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%.4g", v);
    return std::string(buf);
  };
  for (size_t i = 0; i < rows.size(); ++i) {
    const VideoIndexRow& r = rows[i];
    const bool train = r.id.evaluation == 0;
    cells.push_back({std::to_string(i + 1), r.file, KindOf(r), std::to_string(r.id.episode),
                     train ? "-" : std::to_string(r.id.evaluation),
                     train ? "-" : std::to_string(r.id.eval_episode), std::to_string(r.id.env_id),
                     r.success ? "yes" : "no", fixed2(r.episode_return), std::to_string(r.frames),
                     sig4(r.mean_u_model), sig4(r.mean_u_aleatoric), sig4(r.mean_u_reward),
                     fixed2(r.bayes_share)});
  }
  std::vector<size_t> width(header.size(), 0);
  for (const auto& line : cells) {
    for (size_t c = 0; c < line.size(); ++c) width[c] = std::max(width[c], line[c].size());
  }
  std::ostringstream out;
  for (const auto& line : cells) {
    std::string text;
    for (size_t c = 0; c < line.size(); ++c) {
      // Text columns (file, kind) left-aligned, numbers right-aligned.
      const bool left = c == 1 || c == 2;
      const std::string pad(width[c] - line[c].size(), ' ');
      text += (c == 0 ? "" : "  ") + (left ? line[c] + pad : pad + line[c]);
    }
    while (!text.empty() && text.back() == ' ') text.pop_back();
    out << text << '\n';
  }
  return out.str();
}

}  // namespace bdrl::review
